"""Shared specs of the sweep tests (small: the compiled modal kernel solves them in < 1 s)."""

from __future__ import annotations

ISSUE_TOML = '''
vehicle = "reference-6cyl"
seed = 1
[design]
method = "saltelli"          # also "montecarlo", "lhs", "sobol", "grid"
samples = 4096
[parameters]
c4 = { dist = "lognormal", rel_sd = 0.05 }
c7 = { dist = "lognormal", rel_sd = 0.05, tie = ["c8"] }
j2 = { dist = "lognormal", rel_sd = 0.05 }
j3 = { dist = "lognormal", rel_sd = 0.05 }
[[evaluate]]
kind = "modal"
use_case = "shuffle=1:1"     # name=gear:mode, as in `drivetrain sensitivity`
'''


def modal_spec(method: str = "montecarlo", samples: int = 5000, chunk: int | None = 1000,
               seed: int = 3, parameters: dict | None = None, **more: dict) -> dict:
    """A modal sweep of shuffle (gear 1, mode 1) and the DMF mode of gear 5."""
    params = parameters or more or {"c4": {"dist": "lognormal", "rel_sd": 0.1},
                            "c7": {"dist": "uniform", "low": 0.8, "high": 1.2, "tie": ["c8"]},
                            "j3": {"dist": "normal", "rel_sd": 0.05},
                            "c2": {"dist": "loguniform", "low": 0.5, "high": 2.0}}
    design = {"method": method, "samples": samples}
    if chunk:
        design["chunk"] = chunk
    return {"vehicle": "reference-6cyl", "seed": seed, "design": design, "parameters": params,
            "evaluate": [{"kind": "modal", "use_case": ["shuffle=1:1", "boom=5:2:lower"]}]}


def issue_toml(folder) -> object:
    """The issue's sweep file, written into ``folder``."""
    path = folder / "scatter.toml"
    path.write_text(ISSUE_TOML)
    return path
