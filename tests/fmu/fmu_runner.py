"""Runs FMUs with FMPy in a process of its own (the tests call it with ``sys.executable``).

pythonfmu's binary runs the slave in the interpreter that loads it; a separate process keeps
the test session's interpreter out of it. Usage: ``python fmu_runner.py SPEC.json OUT.npz``.
The spec is a list of runs: ``{"fmu", "step", "stop", "outputs", "start_values", "input"
(name -> [[t, value], ...]), "block": a package the run must not be able to import}``;
``OUT.npz`` holds ``run<i>_<output>`` and ``run<i>_time``, ``run<i>_log`` (the FMU's messages)
and ``run<i>_error`` (the exception of a failed run).
"""

from __future__ import annotations

import importlib.abc
import json
import sys

import numpy as np


class _Block(importlib.abc.MetaPathFinder):
    def __init__(self, name: str) -> None:
        self.name = name

    def find_spec(self, fullname, path, target=None):
        if fullname == self.name or fullname.startswith(self.name + "."):
            raise ImportError(f"No module named '{fullname}'")
        return None


def main(spec_path: str, out_path: str) -> None:
    from fmpy import extract, simulate_fmu

    runs = json.loads(open(spec_path, encoding="utf-8").read())
    out: dict[str, np.ndarray] = {}
    unzipped: dict[str, str] = {}
    for i, run in enumerate(runs):
        if run.get("block"):
            for key in [k for k in sys.modules if k == run["block"]
                        or k.startswith(run["block"] + ".")]:
                del sys.modules[key]
            sys.modules.pop("drivetrain_fmu", None)  # the FMU's entry module, imported afresh
            sys.meta_path.insert(0, _Block(run["block"]))
        messages: list[str] = []

        def logger(*args, messages=messages):
            messages.append(args[-1].decode() if isinstance(args[-1], bytes) else str(args[-1]))

        signal = None
        if run.get("input"):
            names = list(run["input"])
            times = np.array([p[0] for p in run["input"][names[0]]])
            signal = np.zeros(times.size, dtype=[("time", float)] + [(n, float) for n in names])
            signal["time"] = times
            for n in names:
                signal[n] = [p[1] for p in run["input"][n]]
        fmu = run["fmu"]
        if fmu not in unzipped:
            unzipped[fmu] = extract(fmu)
        try:
            res = simulate_fmu(unzipped[fmu], stop_time=run["stop"], step_size=run["step"],
                               output_interval=run["step"], input=signal,
                               start_values=run.get("start_values", {}),
                               output=run.get("outputs"), logger=logger,
                               debug_logging=bool(run.get("block")))
            out[f"run{i}_time"] = res["time"]
            for name in res.dtype.names:
                out[f"run{i}_{name}"] = res[name]
            out[f"run{i}_error"] = np.array("")
        except Exception as exc:  # the test reads the message
            out[f"run{i}_error"] = np.array(str(exc))
        out[f"run{i}_log"] = np.array("\n".join(messages))
    np.savez(out_path, **out)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
