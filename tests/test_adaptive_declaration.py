"""One declaration of the adaptive law's options (issue 23): apfc.scenario.AdaptiveSpec
declares each once, with the part of the law it belongs to, and
apfc.controllers.fill_gains maps it field by field onto the C++ structs of
_core.AdaptiveGains (cpp/include/apfc/control/adaptation/options.hpp)."""

import numpy as np
import pytest

import apfc
from apfc import _core


def _options_of(struct):
    return {name for name in dir(struct) if not name.startswith("_")}


def test_each_spec_option_is_a_field_of_its_part_and_back():
    """apfc.scenario.AdaptiveSpec declares each option once: its Part names the C++ struct
    that holds a field of the same name, and every field of the parts' structs is declared
    there (so that fill_gains carries every option, with no list kept by hand)."""
    from apfc.controllers import Part
    from apfc.scenario import AdaptiveSpec

    gains = _core.AdaptiveGains()
    declared = {}
    for name, field in AdaptiveSpec.model_fields.items():
        part = next(m for m in field.metadata if isinstance(m, Part))
        declared.setdefault(part.part, set()).add(name)
        target = gains if part.part == "law" else getattr(gains, part.part)
        assert hasattr(target, name), f"{name}: no field of that name in part {part.part}"
    for part in ("dead_zone", "box", "leakage", "composite", "gain"):
        assert _options_of(getattr(gains, part)) == declared[part], part
    # the law's own fields: those of the spec, the shared Lambda and K_S, the parts, and
    # `adaptation` (chosen by the controller's name, "adaptive" or "adaptive_robust")
    assert _options_of(gains) == (declared["law"] | {"Lambda", "K_S", "adaptation"}
                                  | {"dead_zone", "box", "leakage", "composite", "gain"})


def test_fill_gains_carries_every_option(rng):
    """Every option set away from its default in the spec arrives in its C++ field."""
    from apfc import controllers
    from apfc.scenario import AdaptiveSpec

    n = 4
    spec = AdaptiveSpec.of(
        Phi=[0.1, 0.2, 0.3, 0.4], D_FM=0.5, gamma_m=2.0, gamma_I=3.0, Gamma_FS=4.0,
        Gamma_FD=[5.0, 6.0, 7.0, 8.0], v_sw=[[0.1, 0.2]] * n, friction_velocity="desired",
        include_C_I=False, regressor="desired", desired_feedback=1.5, dead_zone=0.01,
        m_bounds=[0.0, 3.0], I_bounds=[-1.0, 1.0], theta_FS_bounds=[-2.0, [1.0, 2.0, 3.0, 4.0]],
        theta_FD_bounds=[0.0, 0.5], leakage="e", sigma_m=0.1, sigma_I=0.2, sigma_FS=0.3,
        sigma_FD=0.4, m_nominal=1.0, I_nominal=0.01, composite=True,
        composite_time_constant=0.2, composite_weight=[1.0, 2.0, 3.0, 4.0],
        composite_step="implicit", composite_friction=True, composite_min_speed=0.05,
        composite_input="applied", composite_gain="least_squares", composite_forgetting=0.3)
    g = controllers.fill_gains(_core.AdaptiveGains(), spec, n)
    np.testing.assert_array_equal(g.Phi, [0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(g.Gamma_FS, np.full((n, 8), 4.0))
    np.testing.assert_array_equal(g.Gamma_FD, np.repeat([[5.0], [6.0], [7.0], [8.0]], 2, axis=1))
    np.testing.assert_array_equal(g.v_sw, [[0.1, 0.2]] * n)
    assert (g.gamma_m, g.gamma_I, g.include_C_I, g.desired_feedback) == (2.0, 3.0, False, 1.5)
    assert g.friction_velocity == _core.FrictionVelocity.desired
    assert g.regressor == _core.Regressor.desired
    np.testing.assert_array_equal(g.dead_zone.dead_zone, np.full(n, 0.01))
    assert (g.box.m_bounds.min, g.box.m_bounds.max) == (0.0, 3.0)
    assert (g.box.I_bounds.min, g.box.I_bounds.max) == (-1.0, 1.0)
    np.testing.assert_array_equal(g.box.theta_FS_bounds.max,
                                  np.repeat([[1.0], [2.0], [3.0], [4.0]], 8, axis=1))
    np.testing.assert_array_equal(g.box.theta_FD_bounds.max, np.full((n, 2), 0.5))
    lo = g.leakage
    assert (lo.leakage, lo.sigma_m, lo.sigma_I, lo.sigma_FS, lo.sigma_FD, lo.m_nominal,
            lo.I_nominal) == (_core.Leakage.e, 0.1, 0.2, 0.3, 0.4, 1.0, 0.01)
    c = g.composite
    assert (c.composite, c.composite_time_constant, c.composite_step, c.composite_friction,
            c.composite_input) == (True, 0.2, _core.CompositeStep.implicit, True,
                                   _core.CompositeInput.applied)
    np.testing.assert_array_equal(c.composite_weight, [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(c.composite_min_speed, np.full(n, 0.05))
    assert (g.gain.composite_gain, g.gain.composite_forgetting) == (
        _core.CompositeGain.least_squares, 0.3)


@pytest.mark.parametrize("options, field", [
    (dict(composite_frction=True), "composite_frction"),      # an unknown option
    (dict(leakage="sideways"), "leakage"),                     # an unknown choice
    (dict(composite_time_constant="0.1"), "composite_time_constant"),
    (dict(m_bounds=[0.0]), "m_bounds"),
])
def test_bad_option_is_one_line_naming_the_field(options, field):
    from apfc import controllers
    from apfc.errors import GainsError

    robot = apfc.robot.builtin.scara()
    base = dict(Phi=0.05, gamma_m=1.0, gamma_I=1.0, Gamma_FS=1.0, Gamma_FD=1.0, v_sw=0.05)
    with pytest.raises(GainsError, match=field) as error:
        controllers.adaptive(robot, 5.0, 10.0, **base, **options)
    assert "\n" not in str(error.value)
