"""`apfc demo`: the payload-separated terms of the built-in SCARA at one state."""

from __future__ import annotations

import numpy as np

NAME = "demo"
HELP = "print the payload-separated terms of the built-in SCARA at one state " \
       "(docs/method.md §1, (4))"


def add_arguments(parser) -> None:
    parser.add_argument("--offset", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                        metavar=("X", "Y", "Z"),
                        help="payload centre of mass in the tool flange frame [m]")


def run(args) -> int:
    import apfc

    robot = apfc.robot.builtin.scara(payload_offset=args.offset)
    q = np.array([0.3, -0.8, 0.05, 0.4])
    v = np.array([0.5, -1.0, 0.1, 2.0])
    terms = robot.terms(q, v)
    np.set_printoptions(precision=5, suppress=True, linewidth=120)
    print(f"{robot}")
    print(f"state: q = {q}, q' = {v}")
    for name in ("H_R", "C_R", "D_R", "H_m", "C_m", "D_m", "H_I", "C_I"):
        print(f"\n{name} =\n{getattr(terms, name)}")
    m, inertia = 2.0, 0.004
    H = terms.H(m, inertia)
    print(f"\nwith a payload m = {m} kg, I = {inertia} kg m^2:")
    print(f"H = H_R + m H_m + I H_I =\n{H}")
    print(f"eigenvalues of H: {np.linalg.eigvalsh(H)}")
    return 0
