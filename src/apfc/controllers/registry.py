"""The controllers by name: one registry that the CLI, the Python API, the scenario check,
the sweeps, the gains check and the studies all read.

An entry holds a controller's label (how tables and figures name it), its factory (an
Experiment -> a C++ controller with the scenario's gains), the [controllers.*] table it
reads besides the shared Lambda and K_S, whether it adapts (then the loop logs V and the
estimates against the truth), and its gains check (apfc.gains: the sampled loop's
margins). `register` adds one (a test's dummy controller, a user's own law) and it is seen
everywhere at once; `names()` is the list in registration order.

The default law, `DEFAULT` = "adaptive", is the recommended one of docs/method.md §9.5
(apfc.controllers.variants.default_modifications): the desired regressor, the box, and composite
adaptation with the least-squares gain. It is the law a user gets without choosing
(`apfc simulate`, `apfc.simulate(scenario)`, `apfc reproduce`'s lead row), because it is
the one that survives real sensing (docs/soak.md). The paper's law, exactly (18) with the
table's own fields, is `PAPER` = "adaptive_paper": the name says where it comes from, and
`apfc reproduce` compares it with the paper's printed table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from apfc.errors import ScenarioError

DEFAULT = "adaptive"
PAPER = "adaptive_paper"


class UnknownControllerError(ScenarioError):
    """A controller name that is not in the registry."""


@dataclass(frozen=True)
class Entry:
    name: str
    label: str
    build: Callable  # (apfc.scenario.Experiment) -> a C++ controller
    table: str | None  # the scenario's [controllers.<table>] it reads (None: Lambda, K_S)
    adaptive: bool  # estimates m, I, theta: the loop logs V and the estimates
    # (scenario, payload_scale, delay) -> list[apfc.gains.LoopMargin]; None: not checked
    check: Callable | None = None
    description: str = ""


_ENTRIES: dict[str, Entry] = {}


def register(entry: Entry, replace: bool = False) -> Entry:
    if not isinstance(entry, Entry):
        raise TypeError(f"register takes an apfc.controllers.registry.Entry, got {type(entry).__name__}")
    if entry.name in _ENTRIES and not replace:
        raise ValueError(f"controller {entry.name!r} is registered already")
    _ENTRIES[entry.name] = entry
    return entry


def unregister(name: str) -> None:
    get(name)
    if name in _BUILT_IN:
        raise ValueError(f"controller {name!r} is built in")
    del _ENTRIES[name]


def names() -> tuple[str, ...]:
    return tuple(_ENTRIES)


def get(name: str) -> Entry:
    """The entry of `name`; UnknownControllerError (one line, the known names) if none."""
    entry = _ENTRIES.get(name) if isinstance(name, str) else None
    if entry is None:
        raise UnknownControllerError(f"controller: unknown controller {name!r}; known: "
                                     f"{', '.join(_ENTRIES)}")
    return entry


def label(name: str) -> str:
    entry = _ENTRIES.get(name)
    return entry.label if entry else name


def adaptive_names() -> tuple[str, ...]:
    return tuple(name for name, entry in _ENTRIES.items() if entry.adaptive)


# -- the built-in controllers ---------------------------------------------------------------
def _pid(experiment):
    from apfc import controllers

    p = experiment.scenario.controllers.pid
    return controllers.pid(experiment.robot.nv, p.Kp, p.Ki, p.Kd, p.integral_limit,
                           experiment.timing.control_period)


def _model_based(experiment):
    from apfc import controllers

    gains = experiment.scenario.controllers
    return controllers.model_based(experiment.robot, gains.Lambda, gains.K_S)


def _friction_feedforward(experiment):
    """The model-based law plus the static curve of [controllers.friction_feedforward]'s
    fixed model (apfc.controllers.friction_model)."""
    from apfc import controllers
    from apfc.controllers.friction_model import friction_model

    gains = experiment.scenario.controllers
    return controllers.friction_feedforward(experiment.robot, gains.Lambda, gains.K_S,
                                            friction_model(experiment))


def _adaptive(experiment, adaptation: str, spec):
    """An adaptive controller of `spec` (an apfc.scenario.AdaptiveSpec) on the scenario's
    shared Lambda and K_S."""
    from apfc import controllers

    gains = experiment.scenario.controllers
    return controllers.adaptive(experiment.robot, gains.Lambda, gains.K_S,
                                dt=experiment.timing.control_period, adaptation=adaptation,
                                spec=spec)


def _default_law(experiment):
    """The scenario's table with the default law's modifications (apfc.controllers.variants)."""
    from apfc.controllers import variants
    from apfc.scenario import AdaptiveSpec

    table = experiment.scenario.controllers.adaptive
    modifications = variants.default_modifications(experiment.scenario, experiment.robot)
    return _adaptive(experiment, "paper", AdaptiveSpec.of(**{**dict(table), **modifications}))


def _as_written(experiment):
    """The table as written, for the paper's law (PaperLawFieldError: a field of it is the
    default law's)."""
    from apfc.controllers import variants

    spec = experiment.scenario.controllers.adaptive
    variants.check_paper_table(spec)
    return spec


def _paper_law(experiment):
    return _adaptive(experiment, "paper", _as_written(experiment))


def _robust_law(experiment):
    return _adaptive(experiment, "robust", _as_written(experiment))


def _check(law: str):
    def check(scenario, payload_scale: float = 2.0, delay: bool = False):
        from apfc.gains import check_scenario_law

        return check_scenario_law(scenario, law, payload_scale, delay)
    return check


_BUILT_IN = (
    Entry("pid", "PID", _pid, "pid", False, _check("pid"),
          "independent-joint PID with anti-windup (docs/method.md §7)"),
    Entry("model_based", "model-based", _model_based, None, False, _check("model_based"),
          "the arm's model, no payload, no friction (docs/method.md §7)"),
    Entry("friction_feedforward", "friction feedforward (fixed model)", _friction_feedforward,
          "friction_feedforward", False, _check("friction_feedforward"),
          "the model-based law plus the static friction curve of a model identified once, "
          "at q_d' (docs/method.md §7.1)"),
    Entry(DEFAULT, "adaptive (default)", _default_law, "adaptive", True, _check(DEFAULT),
          "the default law: desired regressor, box, composite least squares "
          "(docs/method.md §9.5)"),
    Entry(PAPER, "adaptive (paper)", _paper_law, "adaptive", True, _check(PAPER),
          "the paper's law, exactly (18) (docs/method.md §5-§6)"),
    # Retired (docs/default-law.md, "The robust variant"): kept under its name for the older
    # results and their bit-for-bit tests; the default law does what it was for.
    Entry("adaptive_robust", "adaptive (robust, retired)", _robust_law, "adaptive", True,
          _check(PAPER), "retired: the paper's law with the dead zone delta = Phi and the "
          "projection of docs/method.md §6"),
)
for _entry in _BUILT_IN:
    register(_entry)
_BUILT_IN = tuple(entry.name for entry in _BUILT_IN)
