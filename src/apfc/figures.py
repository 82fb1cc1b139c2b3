"""Figures in the paper's style. Each function takes data and returns a matplotlib Figure;
saving is the caller's (see `save`).

In every figure the colour is the controller and the line style is the joint (seven
distinct styles, for the Panda's seven joints); every y axis carries the unit of its
joint's type (rad or m, N·m or N); legends sit outside the axes, so they cover no data."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are written to files; no display is assumed
# SVG text stays text (searchable, smaller), in the viewer's fonts.
matplotlib.rcParams["svg.fonttype"] = "none"
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from matplotlib.lines import Line2D  # noqa: E402

from apfc.errors import did_you_mean  # noqa: E402
from apfc.controllers import label  # noqa: E402
from apfc.friction import PiecewiseLinearFriction  # noqa: E402
from apfc.robot.units import REVOLUTE, JointUnits  # noqa: E402


def friction_linearization(model: PiecewiseLinearFriction, joint: str, unit: str = "N·m",
                           velocity_unit: str = "rad/s"):
    """The paper's Fig. 1: the static friction curve tau_FS, the two tangent lines of each
    direction, and the switching velocities v_sw.

    Left: the whole speed range, where d2 touches the curve at +-v_max. Right: a zoom on
    the Stribeck region, where d1 leaves the curve at 0 and crosses d2 at +-v_sw.
    """
    lugre = model.lugre
    vmax_pos, vmax_neg = model.v_max
    vsw_pos, vsw_neg = model.v_sw
    lines = model.lines
    figure, (whole, zoom) = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    styles = {"d1": "tab:blue", "d2": "tab:red"}

    def draw(axes, v_low, v_high, legend):
        v = np.concatenate([np.linspace(v_low, 0, 1500, endpoint=False), [0.0],
                            np.linspace(0, v_high, 1500)[1:]])
        curve = lugre.static_torque(v)
        axes.plot(v, curve, color="black", lw=2.4, label=r"$\tau_{FS}(v)$ (LuGre, static)")
        for name, (a, b) in lines.items():
            sign = 1.0 if name.endswith("+") else -1.0
            v_sw = vsw_pos if sign > 0 else vsw_neg
            v_end = vmax_pos if sign > 0 else vmax_neg
            # Each tangent is drawn solid where (13) selects it and thin beyond.
            active = (0.0, v_sw) if name.startswith("d1") else (v_sw, v_end)
            extended = (0.0, min(3 * v_sw, v_end)) if name.startswith("d1") else (0.0, v_end)
            for (lo, hi), width, alpha in ((extended, 1.0, 0.5), (active, 2.0, 1.0)):
                segment = sign * np.linspace(lo, hi, 200)
                keep = (segment >= v_low) & (segment <= v_high)
                axes.plot(segment[keep], a + b * segment[keep], color=styles[name[:2]],
                          ls="--", lw=width, alpha=alpha,
                          label=(f"${name[:2]}$: " + ("tangent at $0^\\pm$" if name[1] == "1"
                                 else "tangent at $\\pm v_{max}$"))
                          if (legend and sign > 0 and width > 1) else None)
        ymin, ymax = curve.min(), curve.max()
        pad = 0.15 * (ymax - ymin)
        axes.set_ylim(ymin - pad, ymax + pad)
        for sign, v_sw in ((+1, vsw_pos), (-1, vsw_neg)):
            if v_low <= sign * v_sw <= v_high:
                axes.axvline(sign * v_sw, color="gray", lw=0.8, ls=":")
                axes.annotate(
                    f"$v_{{sw{'+' if sign > 0 else '-'}}}$={v_sw:.3g}",
                    xy=(sign * v_sw, ymin - pad), xytext=(3 * sign, 6),
                    textcoords="offset points", ha="left" if sign > 0 else "right",
                    fontsize=8, color="dimgray")
        axes.axhline(0, color="black", lw=0.5)
        axes.set_xlabel(f"joint velocity v [{velocity_unit}]")
        axes.set_ylabel(f"friction [{unit}]")
        axes.grid(alpha=0.3)
        if legend:
            axes.legend(loc="upper left", fontsize=8)

    draw(whole, -vmax_neg, vmax_pos, legend=True)
    whole.set_title(f"{joint}: static friction, two tangent lines per direction")
    draw(zoom, -6 * lugre.vs[1], 6 * lugre.vs[0], legend=False)
    zoom.set_title("zoom on the Stribeck region: the lines cross at $\\pm v_{sw}$")
    return figure


def scenario_friction(scenario, joint: str):
    """Fig. 1 for one joint of a scenario: its true LuGre friction and two-line model.
    Returns (figure, the PiecewiseLinearFriction). ValueError if the joint has none."""
    specs = {spec.joint: spec for spec in scenario.friction}
    if joint not in specs:
        raise ValueError(f"joint {joint!r} has no friction in scenario {scenario.name!r}"
                         f"{did_you_mean(joint, specs)}; joints with friction: "
                         f"{', '.join(specs) or 'none'}")
    spec = specs[joint]
    model = PiecewiseLinearFriction.from_lugre(spec.lugre(), spec.v_max)
    arm = scenario.robot_model().pinocchio_model()
    prismatic = "P" in arm.joints[arm.getJointId(joint)].shortname()
    units = ("N", "m/s") if prismatic else ("N·m", "rad/s")
    return friction_linearization(model, joint, *units), model


def save(figure, out: Path, formats=("png", "svg")) -> list[Path]:
    """Write `figure` as out.png and out.svg (the suffix of `out` is replaced)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in formats:
        path = out.with_suffix("." + fmt)
        figure.savefig(path, dpi=150)
        written.append(path)
    plt.close(figure)
    return written


CONTROLLER_COLORS = {"pid": "tab:gray", "model_based": "tab:orange", "adaptive": "tab:blue",
                     "adaptive_paper": "tab:red", "adaptive_robust": "tab:green"}
# One line style per joint, told apart for the seven joints of a Panda.
JOINT_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (12, 3)),
                (0, (3, 1, 1, 1, 1, 1, 1, 1)))


def color(name: str) -> str:
    return CONTROLLER_COLORS.get(name, "tab:purple")


def joint_style(i: int):
    return JOINT_STYLES[i % len(JOINT_STYLES)]


def _units(units, n: int) -> list[JointUnits]:
    return list(units) if units is not None else [REVOLUTE] * n


def _controller_legend(figure, names, diverged=None, extra=()):
    """One legend for the figure, below the panels: a colour per controller, and a
    note per diverged controller (its run is not drawn)."""
    handles = [Line2D([], [], color=color(name), lw=2, label=label(name)) for name in names]
    for name, message in (diverged or {}).items():
        when = re.search(r"t = [0-9.eE+-]+ s", message)
        handles.append(Line2D([], [], color=color(name), lw=2, ls=":",
                              label=f"{label(name)}: DIVERGED"
                                    f"{' at ' + when.group(0) if when else ''}, not drawn"))
    handles += list(extra)
    figure.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 4),
                  fontsize=8, frameon=False)


def tracking_errors(results: dict, units=None, diverged: dict | None = None):
    """Fig. 2 in the paper's spirit: the position error |e_i| = |q_i - q_d,i| of each joint
    under each controller, on a log scale so that errors differing tenfold stay readable.
    Each panel's legend (outside, on the right) gives E_A,i per controller."""
    first = next(iter(results.values()))
    n = len(first.joint_names)
    units = _units(units, n)
    figure, axes = plt.subplots(n, 1, figsize=(10, 1.9 * n + 0.8), sharex=True,
                                layout="constrained")
    for i, ax in enumerate(np.atleast_1d(axes)):
        for name, result in results.items():
            ax.semilogy(result.t[1:], np.abs(result.e[1:, i]), color=color(name),
                        ls=joint_style(i), lw=1.1,
                        label=f"{label(name)}: {result.metrics['per_joint']['E_A'][i]:.2e}")
        ax.set_ylabel(f"|e| [{units[i].position}]")
        ax.set_title(f"{first.joint_names[i]}", fontsize=9, loc="left")
        ax.set_ylim(bottom=1e-7)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False,
                  title=f"E_A,i [{units[i].position}]", title_fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    _controller_legend(figure, list(results), diverged)
    figure.suptitle(f"{first.scenario}: position tracking error per joint "
                    f"(line style = joint, colour = controller)", fontsize=10)
    return figure


def _peak_speeds(result) -> np.ndarray:
    """Per joint, the largest speed reached in each direction: (n, 2) as (+, -) magnitudes."""
    return np.stack([np.clip(result.v, 0, None).max(axis=0),
                     np.clip(-result.v, 0, None).max(axis=0)], axis=1)


def estimates(results: dict, cruise_speeds=None, diverged: dict | None = None):
    """The adapted payload mass m^ and inertia I^ over time for each adaptive run, with
    the true values dashed; and, per joint, the adapted static friction at the peak speed
    of each direction, theta^_FS . xi_FS(+-v_c), over the true tau_FS(+-v_c).

    The ratio is drawn for each direction, and it is not a pure friction error: on a
    vertical joint (the SCARA's joint 3) a constant force is the payload's weight as much
    as friction, and the constant terms of theta^_FS take up the weight that m^ gets
    wrong. On the paper's run m^ is below the true mass while joint 3 moves in + (the first
    half), so the + estimate goes below 0; it is above while joint 3 moves in -, so the
    - estimate stays near 0.1 of the true friction (docs/results.md)."""
    from apfc.friction import xi_FS

    first = next(iter(results.values()))
    n = len(first.joint_names)
    figure, axes = plt.subplots(1, 4, figsize=(16, 4.2), layout="constrained")
    truth = first.truth
    for name, result in results.items():
        history = result.estimate_history()
        axes[0].plot(result.t, history["m"], color=color(name))
        axes[1].plot(result.t, history["I"], color=color(name))
        speeds = _peak_speeds(result) if cruise_speeds is None else np.asarray(cruise_speeds)
        for i in range(n):
            v_sw = (result.v_sw[i][0], result.v_sw[i][1])
            for axis, sign, column in ((axes[2], +1.0, 0), (axes[3], -1.0, 1)):
                speed = speeds[i, column] if speeds.ndim == 2 else speeds[i]
                if speed <= 0:
                    continue
                xi = xi_FS(sign * speed, v_sw)
                true_value = np.dot(truth["theta_FS"][i], xi)
                axis.plot(result.t, history["theta_FS"][:, i, :] @ xi / true_value,
                          color=color(name), ls=joint_style(i), lw=1.0)
    axes[0].axhline(truth["m"], color="black", ls="--", lw=0.8)
    axes[1].axhline(truth["I"], color="black", ls="--", lw=0.8)
    for ax in axes[2:]:
        ax.axhline(1.0, color="black", ls="--", lw=0.8)
        ax.axhline(0.0, color="black", lw=0.4)
    axes[0].set_title(r"payload mass $\hat m$", fontsize=9)
    axes[0].set_ylabel("kg")
    axes[1].set_title(r"payload inertia $\hat I$", fontsize=9)
    axes[1].set_ylabel(r"kg m$^2$")
    axes[2].set_title(r"static friction at $+v_{peak}$: estimate / true", fontsize=9)
    axes[3].set_title(r"static friction at $-v_{peak}$: estimate / true", fontsize=9)
    for ax in axes[2:]:
        ax.set_ylabel("ratio [1]")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    joints = [Line2D([], [], color="black", ls=joint_style(i), lw=1.0,
                     label=first.joint_names[i]) for i in range(n)]
    truth_line = [Line2D([], [], color="black", ls="--", lw=0.8, label="true value")]
    _controller_legend(figure, list(results), diverged, extra=truth_line)
    axes[3].legend(handles=joints, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                   frameon=False, title="joint", title_fontsize=7, handlelength=4.5)
    return figure


def sliding_variable(results: dict, scenario, units=None):
    """S_i = e_i' + lambda_i e_i of each adaptive run against its boundary layer +-Phi_i
    (docs/method.md §5-§6): (17) drives |S_i| inside the band. Linear axes, scaled to
    show the whole band and every excursion out of it."""
    from apfc.controllers import per_joint

    first = next(iter(results.values()))
    n = len(first.joint_names)
    units = _units(units, n)
    Phi = per_joint(scenario.controllers.adaptive.Phi, n, "Phi")
    figure, axes = plt.subplots(n, 1, figsize=(10, 1.8 * n + 0.8), sharex=True,
                                layout="constrained")
    for i, ax in enumerate(np.atleast_1d(axes)):
        ax.axhspan(-Phi[i], Phi[i], color="gold", alpha=0.35, lw=0)
        peak = Phi[i]
        for name, result in results.items():
            ax.plot(result.t, result.S[:, i], color=color(name), ls=joint_style(i), lw=1.0)
            peak = max(peak, float(np.abs(result.S[:, i]).max()))
        limit = max(1.4 * Phi[i], 1.05 * peak)
        ax.set_ylim(-limit, limit)
        ax.set_ylabel(f"S [{units[i].velocity}]")
        ax.set_title(f"{first.joint_names[i]}: $\\Phi$ = {Phi[i]:g} {units[i].velocity}",
                     fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    band = [plt.Rectangle((0, 0), 1, 1, color="gold", alpha=0.35, label=r"$\pm\Phi$")]
    _controller_legend(figure, list(results), extra=band)
    figure.suptitle(f"{first.scenario}: the sliding variable S = e' + Λe against its "
                    "boundary layer ±Φ", fontsize=10)
    return figure


def dynamic_friction_estimates(results: dict, units=None):
    """The adapted bound on the dynamic friction (6), theta^_FD,i = (a^_D, b^_D), over time
    for each adaptive run. Under the paper's law (18) both only grow (|S| > 0 always);
    the robust variant freezes them inside the boundary layer."""
    first = next(iter(results.values()))
    n = len(first.joint_names)
    units = _units(units, n)
    figure, axes = plt.subplots(n, 2, figsize=(11, 1.7 * n + 0.8), sharex=True,
                                layout="constrained", squeeze=False)
    for name, result in results.items():
        history = result.estimate_history()
        for i in range(n):
            for k in range(2):
                axes[i, k].plot(result.t, history["theta_FD"][:, i, k], color=color(name),
                                ls=joint_style(i), lw=1.0)
    for i in range(n):
        u = units[i]
        axes[i, 0].set_ylabel(f"$\\hat a_D$ [{u.effort}]")
        axes[i, 1].set_ylabel(f"$\\hat b_D$ [{u.effort} s/{u.position}]")
        axes[i, 0].set_title(first.joint_names[i], fontsize=9, loc="left")
        for k in range(2):
            axes[i, k].grid(alpha=0.3)
    for k in range(2):
        axes[-1, k].set_xlabel("t [s]")
    _controller_legend(figure, list(results))
    figure.suptitle(f"{first.scenario}: the adapted dynamic-friction bound "
                    r"$\hat\theta_{FD}$ = ($\hat a_D$, $\hat b_D$), (6) and (18)", fontsize=10)
    return figure
