"""Issue 17: sweep files that gave nonsense, NaN, a 29 TiB allocation or a sweep whose every
sample failed with exit 0 are refused before any sample is drawn: exit 2 and one line naming
the sweep file, the key as written, the value and what is wrong."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.sweep import evaluate as evaluate_module
from drivetrain.sweep.designs import SALTELLI_MIN
from drivetrain.sweep.parameters import LOGNORMAL_MAX_SD, NORMAL_MAX_REL_SD

runner = CliRunner()

HEAD = '''vehicle = "reference-6cyl"
seed = 1
[design]
method = "{method}"
samples = {samples}
[parameters]
c4 = {{ dist = "{dist}", rel_sd = {rel_sd} }}
'''
MODAL = '''[[evaluate]]
kind = "modal"
use_case = "shuffle=1:1"
'''


def _file(tmp_path, evaluate: str = MODAL, method: str = "montecarlo", samples: str = "50",
          dist: str = "lognormal", rel_sd: str = "0.05"):
    path = tmp_path / "my-sweep.toml"
    path.write_text(HEAD.format(method=method, samples=samples, dist=dist, rel_sd=rel_sd)
                    + evaluate)
    return path


def _tipin(*lines: str) -> str:
    return "\n".join(['[[evaluate]]', 'kind = "tip-in"', *lines]) + "\n"


def _response(*lines: str) -> str:
    return "\n".join(['[[evaluate]]', 'kind = "response"', *lines]) + "\n"


CASES = {
    # case: (file arguments, key as written, value as printed, words of the reason)
    "rel_sd = 1e6": ({"rel_sd": "1e6"}, "parameters.c4.rel_sd", "1000000.0", "at most 1"),
    "rel_sd = 10": ({"rel_sd": "10"}, "parameters.c4.rel_sd", "10.0", "at most 1"),
    "normal rel_sd = 0.5": ({"dist": "normal", "rel_sd": "0.5"}, "parameters.c4.rel_sd", "0.5",
                            "not positive"),
    "rel_sd = nan": ({"rel_sd": "nan"}, "parameters.c4.rel_sd", None, "finite"),
    "saltelli samples = 1": ({"method": "saltelli", "samples": "1"}, "design.samples", "1",
                             f"at least {SALTELLI_MIN}"),
    "samples = 1e12": ({"samples": "1e12"}, "design.samples", "1000000000000", "of memory"),
    "band_hz = [2.6, 2.4]": ({"evaluate": MODAL + "band_hz = [2.6, 2.4]\n"},
                             "evaluate.0.band_hz", "[2.6, 2.4]", "low < high"),
    "tip-in gear = 9": ({"evaluate": _tipin("gear = 9")}, "evaluate.0.gear", "9",
                        "does not exist"),
    "tip-in metrics = [frequncy]": ({"evaluate": _tipin('metrics = ["frequncy"]')},
                                    "evaluate.0.metrics", "'frequncy'",
                                    "did you mean 'frequency'"),
    "tip-in duration = 0": ({"evaluate": _tipin("duration = 0")}, "evaluate.0.duration", "0",
                            "greater than 0"),
    "tip-in t_tip after the end": ({"evaluate": _tipin("t_tip = 5", "duration = 1")},
                                   "evaluate.0.t_tip", "5.0", "before the end"),
    "response element = c99": ({"evaluate": _response('element = "c99"')},
                               "evaluate.0.element", "'c99'", "no such spring"),
    "response rpm = 1500:900:20": ({"evaluate": _response('rpm = "1500:900:20"')},
                                   "evaluate.0.rpm", "'1500:900:20'", "START:STOP:STEP"),
    "response damping = zeta=-1": ({"evaluate": _response('damping = "zeta=-1"')},
                                   "evaluate.0.damping", "'zeta=-1'", "damping ratio"),
    "response gear = 9": ({"evaluate": _response("gear = 9")}, "evaluate.0.gear", "9",
                          "does not exist"),
    "evaluation without kind": ({"evaluate": "[[evaluate]]\nname = 'x'\n"},
                                "evaluate.0.kind", None, "needs kind"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_refused_before_any_sample_in_one_line(tmp_path, monkeypatch, case):
    def no_sampling(self, *args, **kwargs):
        raise AssertionError("a sample was evaluated")

    monkeypatch.setattr(evaluate_module.Problem, "evaluate_block", no_sampling)
    arguments, key, value, words = CASES[case]
    path = _file(tmp_path, **arguments)
    out = runner.invoke(app, ["sweep", str(path)])
    assert out.exit_code == 2, out.output
    lines = out.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.output, out.output
    line = lines[0]
    assert "my-sweep.toml" in line and f"key '{key}'" in line, line
    if value is not None:
        assert f"= {value}:" in line, line
    assert words in line, line


def test_the_bounds_are_where_the_documented_reasons_put_them():
    """The normal bound is the 3-sigma point: Phi(-3) = 0.13 % of the samples not positive; the
    log-normal bound 1 keeps the 5 % factor at exp(-1.645) = 0.19 (closed forms)."""
    import math

    from scipy.stats import norm

    assert norm.cdf(-1.0 / NORMAL_MAX_REL_SD) == pytest.approx(0.00135, abs=1e-5)
    assert math.exp(-norm.ppf(0.95) * LOGNORMAL_MAX_SD) == pytest.approx(0.193, abs=1e-3)


def test_the_largest_accepted_scatter_runs_and_stays_finite(tmp_path):
    """At the bounds themselves the sweep runs: finite, positive frequencies for every sample
    (log-normal) and failures only for non-positive draws (normal: none among 2000)."""
    import json

    for dist, rel_sd in (("lognormal", LOGNORMAL_MAX_SD), ("normal", NORMAL_MAX_REL_SD)):
        path = _file(tmp_path, samples="2000", dist=dist, rel_sd=repr(rel_sd))
        out = runner.invoke(app, ["sweep", str(path), "--json"])
        assert out.exit_code == 0, out.output
        shuffle = json.loads(out.stdout)["outputs"]["shuffle"]
        q = shuffle["quantiles_hz"]
        assert 0 < q["0.05"] < q["0.5"] < q["0.95"]
