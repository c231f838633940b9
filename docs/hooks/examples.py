"""MkDocs hook: the scripts of ``examples/`` as pages, and the root CONTRIBUTING/CHANGELOG.

Every example becomes ``examples/<name>.md`` with its docstring as the introduction and its
source. Scripts that run quickly are executed at build time (so their output on the page cannot
rot); a script that takes an output folder (``sys.argv[1]``) writes its figures there, and they
are shown on the page. The engine examples need the engine kernel (a long first compile) and are
not executed here: the test suite runs every example (``tests/foundation/test_examples.py``).

``DRIVETRAIN_DOCS_RUN_EXAMPLES=0`` skips the execution (source only), e.g. for a quick build.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
# executed at build time (measured: about 35 s together with warm numba caches)
RUN = ("custom_network", "how_much", "modal_and_sensitivities", "palliation_measures",
       "forced_response", "tip_in_shuffle")
TIMEOUT = 240.0  # seconds per script; a cold numba cache compiles the kernels first
ROOT_PAGES = {"development/contributing.md": "CONTRIBUTING.md",
              "development/changelog.md": "CHANGELOG.md"}


def _run(script: Path, out: Path) -> tuple[str, float]:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT / "src"))
    start = time.perf_counter()
    done = subprocess.run([sys.executable, str(script), str(out)], cwd=out, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"example {script.name} failed:\n{done.stderr[-2000:]}")
    return done.stdout, time.perf_counter() - start


def _page(script: Path, output: str | None, figures: list[str]) -> str:
    source = script.read_text(encoding="utf-8")
    doc = ast.get_docstring(ast.parse(source)) or script.stem
    title, _, rest = doc.partition("\n")
    lines = [f"# {title.rstrip('.')}", "", rest.strip(), "",
             f"Source: `examples/{script.name}`", "", "```python", source.rstrip(), "```", ""]
    if output is not None:
        lines += ["## Output", "", "Printed when the site was built:", "", "```text",
                  output.rstrip(), "```", ""]
    else:
        lines += ['!!! note "Not executed here"', "",
                  "    This example needs the compiled engine model (a first compile takes "
                  "minutes);", "    the test suite runs it (`tests/foundation/test_examples.py`).",
                  ""]
    for fig in figures:
        lines += [f"![{Path(fig).stem}]({Path(fig).name})", ""]
    return "\n".join(lines)


def on_files(files: Files, config) -> Files:
    for uri, name in ROOT_PAGES.items():
        files.append(File.generated(config, uri, content=(ROOT / name).read_text("utf-8")))
    run = os.environ.get("DRIVETRAIN_DOCS_RUN_EXAMPLES", "1") != "0"
    scripts = sorted(EXAMPLES.glob("*.py"))
    index = ["# Examples", "",
             "The scripts of `examples/`, each run by the test suite "
             "(`tests/foundation/test_examples.py`). Run one with `python examples/NAME.py`.",
             ""]
    with tempfile.TemporaryDirectory(prefix="drivetrain-docs-") as tmp:
        for script in scripts:
            output, figures = None, []
            if run and script.stem in RUN:
                out = Path(tmp) / script.stem
                out.mkdir()
                output, seconds = _run(script, out)
                for png in sorted(out.rglob("*.png")):
                    uri = f"examples/{png.name}"
                    files.append(File.generated(config, uri, content=png.read_bytes()))
                    figures.append(uri)
            files.append(File.generated(config, f"examples/{script.stem}.md",
                                        content=_page(script, output, figures)))
            doc = (ast.get_docstring(ast.parse(script.read_text("utf-8"))) or "").split("\n")[0]
            index.append(f"- [{script.stem}]({script.stem}.md): {doc}")
    files.append(File.generated(config, "examples/index.md", content="\n".join(index) + "\n"))
    return files
