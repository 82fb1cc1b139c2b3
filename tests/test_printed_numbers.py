"""Every printed number goes through one formatter (issue 22): apfc.robot.units.fmt, with
significant digits, so that no table carries float noise (-99.03999999999999,
0.049999997938846366).

Two checks: the formatting functions of a few commands, fed noisy values, print no number with
more than the formatter's digits; and an ast walk of src/apfc/studies and src/apfc/cli finds no
f-string, format() or %-format with a float presentation type (e, f, g, %) of its own."""

from __future__ import annotations

import ast
import re
import string
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from apfc.robot.units import SIGNIFICANT_DIGITS, fmt

PACKAGE = Path(__file__).resolve().parent.parent / "src" / "apfc"
NOISY = (0.049999997938846366, -99.03999999999999, 1.0000000000000002e-3, 123.45678901234,
         12345.678901234)
NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?", re.IGNORECASE)


def significant_digits(token: str) -> int:
    """The significant digits a printed number shows: 0.0013 -> 2, -99.04 -> 4, 1.234e-03 -> 4."""
    mantissa = token.lstrip("+-").lower().split("e")[0].replace(".", "")
    return len(mantissa.lstrip("0")) or 1


def noisy_numbers(text: str, limit: int = SIGNIFICANT_DIGITS) -> list[str]:
    return [m.group(0) for m in NUMBER.finditer(text) if significant_digits(m.group(0)) > limit]


def test_the_digit_counter_sees_noise_and_passes_clean_numbers():
    assert noisy_numbers("v_sw = (0.049999997938846366, 0.05), E_A -99.03999999999999") == \
        ["0.049999997938846366", "-99.03999999999999"]
    assert noisy_numbers("E_A = 0.0013, -99.04, 1.234e-03, 7 joints") == []


@pytest.mark.parametrize("value", NOISY)
def test_fmt_itself_shows_at_most_its_digits(value):
    assert noisy_numbers(fmt(value)) == []
    assert noisy_numbers(fmt(value, 3, signed=True), 3) == []
    assert float(fmt(value)) == pytest.approx(value, rel=5e-4)


def test_fmt_signed_puts_a_plus_before_positive_numbers_only():
    assert fmt(0.0123456, 3, signed=True) == "+0.0123"
    assert fmt(-0.5, signed=True) == "-0.5" and fmt(0.0, signed=True) == "0"
    assert fmt(3, signed=True) == "+3" and fmt((1.0, -2.0), signed=True) == "(+1, -2)"


def _simulate_result(value: float, names=("joint1", "joint2", "joint3", "joint4")):
    n = len(names)
    metrics = {"E_A": value, "friction_share": abs(value) % 1,
               "per_joint": {key: np.full(n, value) for key in ("E_A", "rms_error", "max_error")},
               "status": "ok", "status_reason": "",
               "final_estimates": {"m": value, "m_true": value, "I": value, "I_true": value}}
    return SimpleNamespace(metrics=metrics, joint_names=list(names), controller="pid",
                           plant="pinocchio", t=np.array([0.0, 2.0000000000000004]))


@pytest.mark.parametrize("value", NOISY)
def test_simulate_summary_prints_no_float_noise(value):
    from apfc.cli.simulate import summary
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import PAPER_SCARA

    text = summary(Scenario.from_toml(PAPER_SCARA), _simulate_result(value))
    assert noisy_numbers(text) == [], text
    assert fmt(value) in text


@pytest.mark.parametrize("value", NOISY)
def test_soak_table_prints_no_float_noise(value):
    from apfc.studies.soak import format_table

    row = {"controller": "a_rather_long_variant_name", "E_A_mean": value,
           "E_A_last_window": value, "last_over_best": value, "torque_variation": value,
           "largest": {"m": value, "I": value, "theta_FS": value, "theta_FD": value},
           "wall_time": value, "cpu_time": value, "diverged_at": None, "status": "ok"}
    text = format_table([row, dict(row, controller="pid", diverged_at=abs(value))], 3 * value)
    assert noisy_numbers(text) == [], text
    width = len(row["controller"])  # the first column is as wide as the longest name
    for line in text.splitlines()[1:]:
        assert line[width + 1:width + 11].strip() == fmt(value, 3), line  # E_A mean


@pytest.mark.parametrize("value", NOISY)
def test_reproduce_table_prints_no_float_noise(value):
    import json

    from apfc.studies.reproduce import format_table

    document = json.loads((PACKAGE.parent.parent / "docs" / "results" /
                           "reproduce-paper_scara-pinocchio.json").read_text())

    def noisy(node):  # every float of the document replaced by a noisy value
        if isinstance(node, dict):
            return {k: noisy(v) for k, v in node.items()}
        if isinstance(node, list):
            return [noisy(v) for v in node]
        return value if isinstance(node, float) else node

    text = format_table(noisy(document))
    assert noisy_numbers(text) == [], text


@pytest.mark.parametrize("value", NOISY)
def test_identification_tables_print_no_float_noise(value):
    import json

    from apfc.studies.identification import markdown

    document = json.loads((PACKAGE.parent.parent / "docs" / "results" / "identification" /
                           "roundtrip.json").read_text())

    def noisy(node):  # every finite float of the document replaced by a noisy value
        if isinstance(node, dict):
            return {k: noisy(v) for k, v in node.items()}
        if isinstance(node, list):
            return [noisy(v) for v in node]
        return value if isinstance(node, float) and np.isfinite(node) else node

    text = markdown(noisy(document))
    assert noisy_numbers(text) == [], text
    assert f"{fmt(100 * value, 2, signed=True)} % ({fmt(value, 2)} SE)" in text  # the payload's m


def test_check_gains_report_prints_no_float_noise():
    from apfc.gains import GainReport, LoopMargin

    report = GainReport(1.0000000000000002e-3, (0.049999997938846366, 0.30000000000000004),
                        [LoopMargin("pid", "joint1", "Kp/Ki/Kd", 2.0000000000000004,
                                    0.9900000000000001)])
    assert noisy_numbers(report.format() + report.verdict(), 6) == []


# -- the source walk ----------------------------------------------------------------------------
WINGS = ("studies", "cli")
# A float presentation type at the end of a format spec: .3g, 10.4e, .2f, .1%, g.
FLOAT_SPEC = re.compile(r"(\.\d*)?[eEfFgG%]$")
# Functions whose float formats stay because the text is not printed to a reader.
NOT_PRINTED = {
    "apfc.studies.own_robot_table.measure": "its output file's name (_dt0.002)",
    "apfc.cli.fuzz_inputs._write_inputs": "a CSV file's time column",
}
ALLOWED = NOT_PRINTED


def _spec_text(spec: ast.AST) -> str:
    """The literal characters of a format spec (nested fields such as {width} left out)."""
    if isinstance(spec, ast.JoinedStr):
        return "".join(v.value for v in spec.values if isinstance(v, ast.Constant))
    return spec.value if isinstance(spec, ast.Constant) and isinstance(spec.value, str) else ""


def _brace_specs(text: str) -> list[str]:
    """The specs of the replacement fields of a str.format template: "{:.3g}" -> [".3g"]."""
    return [spec for _, _, spec, _ in string.Formatter().parse(text) if spec]


def float_formats(tree: ast.AST, module: str):
    """(qualified function, line, spec) of every float format in the tree."""
    def walk(node, scope):
        for child in ast.iter_child_nodes(node):
            inner = scope
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                inner = f"{scope}.{child.name}"
            if isinstance(child, ast.FormattedValue) and child.format_spec is not None:
                spec = _spec_text(child.format_spec)
                if FLOAT_SPEC.search(spec):
                    yield inner, child.lineno, spec
            elif isinstance(child, ast.Call):
                func = child.func
                if isinstance(func, ast.Name) and func.id == "format" and len(child.args) == 2:
                    spec = _spec_text(child.args[1])
                    if FLOAT_SPEC.search(spec):
                        yield inner, child.lineno, spec
                if (isinstance(func, ast.Attribute) and func.attr == "format"
                        and isinstance(func.value, ast.Constant) and isinstance(func.value.value, str)):
                    for spec in _brace_specs(func.value.value):
                        if FLOAT_SPEC.search(spec):
                            yield inner, child.lineno, spec
            elif (isinstance(child, ast.BinOp) and isinstance(child.op, ast.Mod)
                  and isinstance(child.left, ast.Constant) and isinstance(child.left.value, str)):
                for spec in re.findall(r"%[-+ #0]*\d*(?:\.\d+)?[eEfFgG]", child.left.value):
                    yield inner, child.lineno, spec
            yield from walk(child, inner)

    yield from walk(tree, module)


def _allowed(function: str) -> bool:
    return any(function == name or function.startswith(name + ".") for name in ALLOWED)


def test_no_study_or_command_formats_a_float_on_its_own():
    offenders = []
    for wing in WINGS:
        for path in sorted((PACKAGE / wing).rglob("*.py")):
            module = "apfc." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
            for function, line, spec in float_formats(ast.parse(path.read_text()), module):
                if not _allowed(function):
                    offenders.append(f"{path.relative_to(PACKAGE)}:{line} {function}: ':{spec}'")
    assert not offenders, "print through apfc.robot.units.fmt:\n" + "\n".join(offenders)


def test_every_not_printed_entry_still_formats_a_float():
    # An entry that no longer formats a float leaves the list.
    found = set()
    for wing in WINGS:
        for path in sorted((PACKAGE / wing).rglob("*.py")):
            module = "apfc." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
            found.update(f for f, _, _ in float_formats(ast.parse(path.read_text()), module))
    assert {name for name in NOT_PRINTED if not any(f == name or f.startswith(name + ".")
                                                for f in found)} == set()


def test_the_walker_finds_every_kind_of_float_format():
    source = ('def f(x, w):\n'
              '    a = f"{x:.3g} {x:>{w}.2f} {x:e} {x:.1%} {x:>8s} {x:d} {x:<{w}}"\n'
              '    b = format(x, ".4f") + "{:.2e}".format(x) + "%.3f s" % x + "{:>5}".format(x)\n'
              '    return a + b\n')
    specs = [spec for _, _, spec in float_formats(ast.parse(source), "m")]
    assert sorted(specs) == sorted([".3g", ">.2f", "e", ".1%", ".4f", ".2e", "%.3f"])
    assert {function for function, _, _ in float_formats(ast.parse(source), "m")} == {"m.f"}
