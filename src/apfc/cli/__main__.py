import sys

from apfc.cli import main

sys.exit(main())
