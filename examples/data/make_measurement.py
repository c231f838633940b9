"""Write the example inputs that the README's commands name: trace.csv and run.mf4.

Both are synthetic, made here so that every documented command runs as printed:

``trace.csv``
    An engine torque trace for ``drivetrain simulate tip-in --torque trace.csv``: the level-road
    load of the reference vehicle in 1st gear at 18 km/h (about 4 N*m), then at 0.5 s a 20 ms
    ramp to 150 N*m (the defaults of ``TipIn``), 1 kHz, 3 s.
``run.mf4``
    A "measured" longitudinal acceleration for ``drivetrain simulate compare``: the step
    response of a damped oscillator, ``a(t) = a_ss (1 - exp(-zeta w t) (cos(w_d t) +
    zeta / sqrt(1 - zeta^2) sin(w_d t)))`` after the tip-in, with the shuffle frequency of the
    full model (2.9 Hz, README table), damping ratio 0.1, the steady acceleration
    ``a_ss = dT u3 u6 / (r m)`` of the reference vehicle (rotating inertias neglected) and white
    noise of 0.005 m/s^2 (seeded). It is not a recording of a real car.

Run:  python examples/data/make_measurement.py [[-o] FOLDER]   (default: the current folder)

It never replaces a file: a file of that name that already holds the same data is left as it
is ("up to date"), any other refuses the run with one line (exit 2) before anything is written.
Each file is written beside its place and linked into it, so an interrupted run leaves no
half-written file.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

T_TIP = 0.5  # s, tip-in time (TipIn default)
RISE = 0.02  # s, ramp time (TipIn default)
T_BASE, T_STEP = 4.0, 150.0  # N*m, before and after the tip-in
# reference-6cyl.toml: 1st gear 4.055, final drive 3.077, dynamic radius 0.314 m, mass 1640 kg
U3, U6, RADIUS, MASS = 4.055, 3.077, 0.314, 1640.0
F_SHUFFLE, ZETA = 2.9, 0.1  # Hz (README: full model, 1st gear), damping ratio (assumed)


def torque_trace(t: np.ndarray) -> np.ndarray:
    """Engine torque [N*m]: base load, linear ramp over RISE from T_TIP, then the step value."""
    ramp = np.clip((t - T_TIP) / RISE, 0.0, 1.0)
    return T_BASE + (T_STEP - T_BASE) * ramp


def acceleration(t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Synthetic measured acceleration [m/s^2]: damped step response after the tip-in."""
    a_ss = (T_STEP - T_BASE) * U3 * U6 / (RADIUS * MASS)
    w = 2.0 * math.pi * F_SHUFFLE
    wd = w * math.sqrt(1.0 - ZETA**2)
    tau = np.clip(t - T_TIP, 0.0, None)
    step = 1.0 - np.exp(-ZETA * w * tau) * (np.cos(wd * tau)
                                            + ZETA / math.sqrt(1.0 - ZETA**2) * np.sin(wd * tau))
    return a_ss * step + rng.normal(0.0, 0.005, t.size)


class Refused(Exception):
    """A file of the same name exists and holds other data: nothing is written."""


def _trace_text() -> str:
    t = np.round(np.arange(0.0, 3.0 + 5e-4, 1e-3), 6)
    rows = "".join(f"{ti:.3f},{ti_q:.6g}\n" for ti, ti_q in zip(t, torque_trace(t), strict=True))
    return "time [s],torque [N*m]\n" + rows


def _measurement() -> tuple[np.ndarray, np.ndarray]:
    tm = np.round(np.arange(0.0, 3.0 + 1e-3, 2e-3), 6)
    return tm, acceleration(tm, np.random.default_rng(8))


def _same_measurement(path: Path, tm: np.ndarray, acc: np.ndarray) -> bool:
    """``path`` is an MDF file whose acceleration channel holds exactly ``tm``, ``acc``."""
    from asammdf import MDF

    try:
        with MDF(str(path)) as mdf:
            sig = mdf.get("acceleration")
            return (np.array_equal(sig.timestamps, tm) and np.array_equal(sig.samples, acc)
                    and str(sig.unit) == "m/s^2")
    except Exception:  # noqa: BLE001 - not an MDF file or no such channel: other data
        return False


def _link_new(tmp: Path, path: Path) -> None:
    """Move the finished ``tmp`` to ``path`` unless ``path`` exists (no replacement, ever)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # a normally created file, not mkstemp's owner-only mode
    try:
        os.link(tmp, path)  # fails if path exists: atomic and never clobbers
    except FileExistsError:
        raise Refused(f"{path} appeared while writing; it was kept") from None
    except OSError:  # a file system without hard links
        if path.exists():
            raise Refused(f"{path} appeared while writing; it was kept") from None
        os.rename(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def write(folder: Path) -> list[Path]:
    """Write trace.csv and run.mf4 into ``folder``; return the paths written.

    A file that already holds the same data is left untouched (and not returned).

    Raises
    ------
    Refused
        If a file of either name holds other data (checked for both before writing).
    """
    from asammdf import MDF, Signal

    folder.mkdir(parents=True, exist_ok=True)
    csv, mf4 = folder / "trace.csv", folder / "run.mf4"
    text = _trace_text()
    tm, acc = _measurement()
    up_to_date = {csv: csv.is_file() and csv.read_bytes() == text.encode("utf-8"),
                  mf4: mf4.is_file() and _same_measurement(mf4, tm, acc)}
    for path, same in up_to_date.items():
        if (path.exists() or path.is_symlink()) and not same:
            raise Refused(f"{path} exists and holds other data: it is kept and nothing is "
                          "written; give another folder (python examples/data/"
                          "make_measurement.py FOLDER)")
    written = []
    if not up_to_date[csv]:
        fd, tmp = tempfile.mkstemp(prefix=".trace.csv.", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        _link_new(Path(tmp), csv)
        written.append(csv)
    if not up_to_date[mf4]:
        fd, tmp = tempfile.mkstemp(prefix=".run.mf4.", suffix=".tmp.mf4", dir=folder)
        os.close(fd)
        mdf = MDF()
        mdf.append([Signal(acc, tm, name="acceleration", unit="m/s^2",
                           comment="synthetic: see make_measurement.py")])
        try:
            saved = Path(mdf.save(tmp, overwrite=True))
        finally:
            mdf.close()
        _link_new(saved, mf4)
        if saved != Path(tmp):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        written.append(mf4)
    return written


def main(argv: list[str]) -> int:
    """Command line: ``[[-o] FOLDER]``; one line and exit code 2 on bad use or a refusal."""
    args = list(argv)
    if args[:1] in (["-o"], ["--out"]):
        args = args[1:]
        if not args:
            print("error: -o needs a folder", file=sys.stderr)
            return 2
    if len(args) > 1 or (args and args[0].startswith("-")):
        print(f"error: unexpected argument(s) {' '.join(argv)!r}; usage: python "
              "examples/data/make_measurement.py [[-o] FOLDER]", file=sys.stderr)
        return 2
    folder = Path(args[0]) if args else Path.cwd()
    if folder.exists() and not folder.is_dir():
        print(f"error: {folder} is a file, not a folder", file=sys.stderr)
        return 2
    try:
        written = write(folder)
    except Refused as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path in written:
        print(f"wrote {path}")
    for path in (folder / "trace.csv", folder / "run.mf4"):
        if path not in written:
            print(f"up to date: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
