"""Identified values as the a-priori knowledge of `apfc init --friction` (docs/identification.md,
"From identified values to a scenario").

The rule for the robust term's bound (docs/method.md §3, (14), §5, (17)): D_FM bounds the
error d of the two-line model while theta^_FS is still learning from 0, which reaches the
static friction level at low speed. With the placeholder it is the class value of Fs; with
identified friction it is the identified Fs plus 3 standard errors, the larger of the two
directions, per joint:

    D_FM,i = max over directions (Fs + 3 SE(Fs))

and Phi follows from D_FM by apfc.gains.suggest's rule (Phi = 2 D_FM / K_S). The guess of
the switching velocity is the identified two-line model's v_sw (docs/method.md (11)).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from apfc.errors import ScenarioError

SIGMAS = 3.0


@dataclass
class Overrides:
    friction: dict          # joint -> its [[friction]] table
    errors: dict            # joint -> its standard errors
    D_FM: np.ndarray        # per joint
    v_sw: list              # per joint [+, -]
    payload: tuple | None   # (mass, inertia) when identified
    payload_note: str
    offset: list | None = None        # the payload offset when apfc identify --fit-offset fitted it
    offset_error: list | None = None  # its standard errors per axis (-1: not determined)
    presliding: dict | None = None    # joint -> its [[identification.presliding]] row
    static_identified: bool = True    # Fc, Fs, vs, Fv from the log (not --presliding-only)

    def friction_lines(self, joint: str, fmt) -> list[str]:
        table, errors = self.friction[joint], self.errors.get(joint, {})
        row = (self.presliding or {}).get(joint, {})
        static = "Fc, Fs, vs, Fv" if self.static_identified else ""
        sigmas = [k for k in ("sigma0", "sigma1") if row.get(f"{k}_identified")]
        what = ", ".join(x for x in (static, ", ".join(sigmas)) if x)
        lines = ["[[friction]]",
                 f"joint = {fmt(joint)}  # IDENTIFIED (apfc identify): {what}; standard "
                 "errors in the comments" if what else
                 f"joint = {fmt(joint)}  # nothing identified for this joint"]
        for key in ("sigma0", "sigma1"):
            if row.get(f"{key}_identified"):
                lines.append(f"{key} = {fmt(table[key])}  # +- {fmt(row[f'{key}_error'])} "
                             "(1 SE, pre-sliding segment)")
            else:
                why = row.get("why", "no pre-sliding segment")
                lines.append(f"{key} = {fmt(table[key])}  # PLACEHOLDER: not identified ("
                             f"{why if len(why) < 60 else 'see the identified file'})")
        for key in ("Fc", "Fs", "vs", "Fv"):
            error = errors.get(f"{key}_error")
            note = f"  # +- {fmt(error)} (1 SE)" if error is not None else ""
            if not self.static_identified:
                note = "  # the identifying scenario's, not identified by the log"
            lines.append(f"{key} = {fmt(table[key])}{note}")
        lines.append(f"v_max = {fmt(table['v_max'])}")
        return lines


def read(path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"--friction {path}: does not exist")
    try:
        document = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError(f"--friction {path}: not valid TOML: {error}") from None
    if not isinstance(document.get("friction"), list) or not document["friction"]:
        raise ScenarioError(f"--friction {path}: no [[friction]] tables (write it with apfc "
                            "identify)")
    document["_source"] = str(path)
    return document


def overrides(document: dict, joints) -> Overrides:
    from apfc.scenario import FrictionSpec

    where = f"--friction {document.get('_source', '')}"
    tables = {}
    for table in document["friction"]:
        try:
            spec = FrictionSpec.model_validate(table)
        except Exception as error:  # pydantic's ValidationError: name the joint and field
            raise ScenarioError(f"{where}: a [[friction]] table is invalid: "
                                f"{' '.join(str(error).split())}") from None
        tables[spec.joint] = table
    unknown = sorted(set(tables) - set(joints))
    if unknown:
        raise ScenarioError(f"{where}: unknown joint(s) {', '.join(unknown)}; the robot's "
                            f"joints are {', '.join(joints)}")
    identification = document.get("identification", {})
    errors = {e["joint"]: e for e in identification.get("friction_errors", [])}
    two_line = {e["joint"]: e for e in identification.get("two_line_model", [])}
    D_FM, v_sw = [], []
    for joint in joints:
        if joint not in tables:
            raise ScenarioError(f"{where}: no [[friction]] table for joint {joint}")
        Fs = np.atleast_1d(tables[joint]["Fs"]).astype(float)
        se = np.atleast_1d(errors.get(joint, {}).get("Fs_error", [0.0, 0.0])).astype(float)
        se = np.where(np.isfinite(se), se, Fs)  # an undetermined Fs: its own size again
        D_FM.append(float(np.max(Fs + SIGMAS * se)))
        v_sw.append([float(x) for x in two_line.get(joint, {}).get("v_sw", [0.05, 0.05])])
    payload = None
    note = ""
    identified = identification.get("identified", [])
    fitted = identification.get("payload_offset")
    offset = offset_error = None
    if "mass" in identified and "payload" in document:
        payload = (float(document["payload"]["mass"]), float(document["payload"]["inertia"]))
        mass_error = identification.get("mass_error", float("nan"))
        inertia_error = identification.get("inertia_error", float("nan"))
        if fitted is not None:
            # [payload] is the joint fit at the fitted offset; the offset fit's errors also
            # carry the offset's own uncertainty (docs/identification.md, "The payload offset")
            offset, offset_error = _offset(fitted, where)
            mass_error = fitted.get("mass_error", mass_error)
            inertia_error = fitted.get("inertia_error", inertia_error)
        note = (f"m = {payload[0]:.4g} +- {mass_error:.2g} kg, "
                f"I = {payload[1]:.4g} +- {inertia_error:.2g} kg m^2"
                + (" at the fitted offset" if offset is not None else ""))
    rows = {r["joint"]: r for r in identification.get("presliding", []) if "joint" in r}
    return Overrides(tables, errors, np.array(D_FM), v_sw, payload, note, offset, offset_error,
                     rows, "Fc" in identified or "identified" not in identification)


def _offset(fitted, where) -> tuple[list, list]:
    """The fitted payload offset and its standard errors from [identification.payload_offset],
    checked: three finite numbers each (an error of -1 marks an axis the motion does not
    determine, which keeps the identifying scenario's value)."""
    values = fitted.get("offset")
    errors = fitted.get("offset_error", [-1.0, -1.0, -1.0])
    for name, x in (("offset", values), ("offset_error", errors)):
        if not (isinstance(x, list) and len(x) == 3 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
                for v in x)):
            raise ScenarioError(f"{where}: [identification.payload_offset] {name} must be 3 "
                                f"finite numbers, got {x!r}")
    return [float(v) for v in values], [float(v) for v in errors]
