"""Issue 8 (model inputs): rigid-body modes from the topology, floating inertias, sensible ranges,
precision limits and one-line messages. Expected values come from limits and closed forms
computed independently of the code under test (a graph search, a reduced chain, scipy)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import ModificationError, ParameterError, PrecisionError
from drivetrain.modal import modal_analysis, modal_sweep
from drivetrain.network import Gear, Inertia, Network, Spring
from drivetrain.network.network import exact_rank
from drivetrain.vehicles import load_vehicle
from foundation.helpers import paper_chain, serial_chain

REFERENCE = Path(str(resources.files("drivetrain.vehicles") / "data" / "reference-6cyl.toml"))
CAR = load_vehicle("reference-6cyl")


def _file(tmp_path: Path, old: str = "", new: str = "", *, prefix: str = "") -> Path:
    text = REFERENCE.read_text()
    if old:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "car.toml"
    path.write_text(prefix + text)
    return path


# -- rigid-body modes are a property of the topology -------------------------------------------
@st.composite
def spring_graphs(draw):
    """Random networks of springs and grounds; returns (network, number of ungrounded groups)
    counted by a plain graph search here (independently of the code under test)."""
    n = draw(st.integers(1, 7))
    edges = draw(st.lists(st.tuples(st.integers(0, n), st.integers(0, n)), max_size=12))
    edges = [(a, b) for a, b in edges if a != b]  # node n is ground
    elements = [Inertia(f"j{i}", draw(st.floats(1e-2, 10.0))) for i in range(n)]
    used = set()
    for k, (a, b) in enumerate(edges):
        used |= {a, b}
        elements.append(Spring(f"c{k}", f"j{a}" if a < n else "ground",
                               f"j{b}" if b < n else "ground", draw(st.floats(10.0, 1e5))))
    # components by depth-first search over the inertias; ground joins nothing but grounds
    adjacency = {i: set() for i in range(n + 1)}
    for a, b in edges:
        adjacency[a].add(b)
        adjacency[b].add(a)
    seen: set[int] = set()
    free = 0
    for start in range(n):
        if start in seen:
            continue
        stack, group = [start], {start}
        while stack:
            for nxt in adjacency[stack.pop()]:
                if nxt not in group:
                    group.add(nxt)
                    if nxt != n:
                        stack.append(nxt)
        seen |= group - {n}
        free += n not in group
    return Network(elements), free


@given(case=spring_graphs())
@settings(max_examples=80, deadline=None)
def test_rigid_body_count_is_the_number_of_ungrounded_groups(case):
    network, expected = case
    assert network.rigid_body_modes == expected
    result = modal_analysis(network)
    assert result.rigid_body_modes == expected
    assert len(result.frequencies_hz) == network.n_dofs - expected
    assert np.all(result.frequencies_hz > 0.0)
    # the compiled kernel counts and numbers the same way
    sweep = modal_sweep(network, backend="numba")
    assert sweep.dataset.attrs["rigid_body_modes"] == expected
    np.testing.assert_allclose(sweep.frequencies_hz[0], result.frequencies_hz, rtol=1e-7)


@given(rows=st.integers(1, 6), cols=st.integers(1, 6), data=st.data())
@settings(max_examples=80, deadline=None)
def test_exact_rank_equals_the_rank_of_small_integer_matrices(rows, cols, data):
    """Against numpy's SVD rank, which is reliable for small integer entries."""
    values = data.draw(st.lists(st.integers(-3, 3), min_size=rows * cols,
                                max_size=rows * cols))
    matrix = np.array(values, dtype=float).reshape(rows, cols)
    assert exact_rank(matrix) == np.linalg.matrix_rank(matrix)


@pytest.mark.parametrize("u2, rigid", [(2.0, 1), (3.0, 0), (2.0 + 2**-50, 0)])
def test_a_spring_loop_through_gears_is_rigid_only_if_the_ratios_agree(u2, rigid):
    """a -s1- x = 2 b and a -s2- y = u2 b: a rigid turn needs phi_a = 2 phi_b = u2 phi_b."""
    ja, jb, c1, c2 = 0.3, 1.2, 500.0, 800.0
    net = Network([Inertia("a", ja), Inertia("b", jb), Spring("s1", "a", "x", c1),
                   Gear("g1", "x", "b", 2.0), Spring("s2", "a", "y", c2),
                   Gear("g2", "y", "b", u2)])
    assert net.rigid_body_modes == rigid
    result = modal_analysis(net) if u2 != 2.0 + 2**-50 else None
    if rigid:  # one elastic mode: both springs in parallel, w^2 = (c1 + c2)(1/ja + u^2/jb)
        assert result.frequencies_hz == pytest.approx(
            [math.sqrt((c1 + c2) * (1 / ja + 4.0 / jb)) / (2 * math.pi)], rel=1e-12)
    elif result is not None:  # two elastic modes: det(C - w^2 M) = 0 with w^2 > 0
        c = net.stiffness_matrix()
        assert np.linalg.det(c) == pytest.approx(c1 * c2 * (u2 - 2.0) ** 2, rel=1e-9)
        assert len(result.frequencies_hz) == 2 and np.all(result.frequencies_hz > 0)
    else:  # ratios 2**-50 apart: exactly not rigid, and the near-zero mode is refused
        with pytest.raises(PrecisionError):
            modal_analysis(net)


def test_widened_limits_accept_a_tiny_inertia_and_precision_still_guards(tmp_path):
    path = _file(tmp_path, 'value = "0.02 kg*m^2"', 'value = "1e-11 kg*m^2"')
    path.write_text(path.read_text() + '\n[limits]\ninertia = ["1e-12 kg*m^2", "10 kg*m^2"]\n')
    car = load_vehicle(path)
    assert car["j1"] == 1e-11 and car.limits["inertia"] == (1e-12, 10.0)
    # c1/j1 ~ 3e16 against the shuffle mode's ~250 rad^2/s^2: beyond 1e12, refused
    with pytest.raises(PrecisionError, match="beyond double precision"):
        modal_analysis(car, 1)
    # 1e-8 kg*m^2 is resolved (condition ~1e11) and the narrowed upper limit holds
    assert modal_analysis(car.modify("j1 = 1e-8 kg*m^2"), 1).frequencies_hz[0] > 0.0
    with pytest.raises(ModificationError, match="sensible range"):
        car.modify("j3 = 20 kg*m^2")


def test_reference_chain_has_no_rigid_body_mode_and_the_free_network_two():
    # rims fixed: none; rims free: the rolling car and the wheels turning against each other
    # through the open differential (2 phi_carrier = phi_l + phi_r leaves one more freedom)
    assert CAR.simplified(1).rigid_body_modes == 0
    assert CAR.network(1).rigid_body_modes == 2


@pytest.mark.parametrize("expression, gear", [
    ("j1 = 1e-7 kg*m^2", 1), ("j4 = 1e-8 kg*m^2", 1), ("j7 = 1e-8 kg*m^2", 1),
    ("c2 = 1e-4 N*m/rad", 5), ("c3[5] = 1e-4 N*m/rad", 5)])
def test_a_tiny_or_soft_element_never_zeroes_a_real_mode(expression, gear):
    """These used to report 0 Hz 'rigid body' for a real mode (relative threshold 1e-10)."""
    variant = CAR.modify(expression)
    result = modal_analysis(variant, gear)
    chain = variant.simplified(gear)
    assert result.rigid_body_modes == 0 and len(result.frequencies_hz) == chain.n_dofs
    assert "rigid body" not in result.labels
    # independent solver: scipy's generalised eigh on the assembled matrices
    omega2 = scipy.linalg.eigh(chain.stiffness_matrix(), chain.mass_matrix(), eigvals_only=True)
    expected = np.sqrt(omega2) / (2 * math.pi)
    # a symmetric eigensolver resolves w^2 to ~eps * max(w^2): relative error of the lowest
    # frequency ~ eps * condition / 2 (with a safety factor 10)
    rtol = 10 * 2.2e-16 * omega2.max() / omega2.min()
    np.testing.assert_allclose(result.frequencies_hz, expected, rtol=rtol)
    # the compiled kernel agrees
    sweep = modal_sweep(chain, chain.stiffness[None, :], chain.inertia[None, :])
    np.testing.assert_allclose(sweep.frequencies_hz[0], result.frequencies_hz, rtol=rtol)
    assert np.all(sweep.frequencies_hz > 0.0)


def test_a_vanishing_end_inertia_leaves_the_chain_without_it():
    """Limit: j1 -> 0 turns j1 and c1 into a massless spring end; the remaining modes are those
    of the chain without them (error O(j1 / j2) = 1e-6), and mode 1 stays the shuffle mode."""
    light = modal_analysis(CAR.modify("j1 = 1e-7 kg*m^2"), 1)
    j = [CAR[f"j{i}"] for i in range(1, 9)]
    c = [CAR.value_in_gear(f"c{i}", 1) for i in range(1, 9)]
    chain = paper_chain(j, c, CAR.value_in_gear("u3", 1), CAR["u6"])
    elements = [e for e in chain.elements if getattr(e, "name", "") not in ("j1", "c1")]
    expected = modal_analysis(Network(elements)).frequencies_hz
    np.testing.assert_allclose(light.frequencies_hz[:7], expected, rtol=1e-5)
    assert light.frequencies_hz[0] == pytest.approx(2.56, abs=0.01)  # the 2.56 Hz


def test_a_very_stiff_spring_acts_as_a_rigid_joint():
    """c = [1e10, 1, 1]: j1 and j2 move as one body (error O(1/1e10))."""
    j = [1.0, 2.0, 0.5]
    stiff = modal_analysis(serial_chain(j, [1e10, 1.0, 1.0])).frequencies_hz
    rigid = serial_chain([j[0] + j[1], j[2]], [1.0, 1.0])
    condition = (stiff[2] / stiff[0]) ** 2  # resolution of w^2: eps * condition
    np.testing.assert_allclose(stiff[:2], modal_analysis(rigid).frequencies_hz,
                               rtol=10 * 2.2e-16 * condition + 1e-9)
    assert stiff[2] == pytest.approx(math.sqrt(1e10 * (1 / j[0] + 1 / j[1])) / (2 * math.pi),
                                     rel=1e-6)


# -- floating inertias and free drivetrains -----------------------------------------------------
FLOATING = '''
[inertias.j11]
value = "0.05 kg*m^2"
title = "an inertia nobody joined"
'''


def test_a_floating_inertia_is_refused_with_its_name(tmp_path):
    path = _file(tmp_path, "# --- springs and dampers", FLOATING + "\n# --- springs and dampers")
    with pytest.raises(ParameterError) as exc:
        load_vehicle(path)
    message = str(exc.value)
    for part in (str(path), "inertias.j11", "not connected", "free = true"):
        assert part in message, message


def test_an_island_sprung_to_ground_is_floating_too(tmp_path):
    island = FLOATING + '''
[springs.c11]
between = ["j11", "ground"]
stiffness = "100 N*m/rad"
'''
    path = _file(tmp_path, "# --- springs and dampers", island + "\n# --- springs and dampers")
    with pytest.raises(ParameterError, match="inertias.j11"):
        load_vehicle(path)


def test_a_free_file_keeps_the_floating_mode_out_of_the_numbers(tmp_path):
    path = _file(tmp_path, "# --- springs and dampers", FLOATING + "\n# --- springs and dampers",
                 prefix="free = true\n")
    car = load_vehicle(path)
    result = modal_analysis(car, 1)
    assert result.rigid_body_modes == 1
    # the elastic modes (numbers and values) are those of the reference without the inertia
    np.testing.assert_allclose(result.frequencies_hz, modal_analysis(CAR, 1).frequencies_hz,
                               rtol=1e-10)
    assert result.to_dict()["rigid_body_modes"] == 1


def test_a_chain_without_rims_needs_free(tmp_path):
    path = _file(tmp_path, 'wheel = "rear right"\n', "")
    text = path.read_text().replace('wheel = "rear left"\n', "", 1)
    path.write_text(text)
    with pytest.raises(ParameterError) as exc:
        load_vehicle(path)
    assert "rigid-body mode" in str(exc.value) and "free = true" in str(exc.value)
    path.write_text("free = true\n" + text)
    free = modal_analysis(load_vehicle(path), 1)
    assert free.rigid_body_modes == 2 and free.frequencies_hz[0] > 0.0


# -- sensible ranges and precision --------------------------------------------------------------
@pytest.mark.parametrize("old, new, key", [
    ('stiffness = "844.4 N*m/rad"', 'stiffness = "1e300 N*m/rad"', "springs.c2.stiffness"),
    ('value = "0.02 kg*m^2"', 'value = "1e-300 kg*m^2"', "inertias.j1.value"),
    ('ratio = 3.077', 'ratio = 1e9', "gears.u6.ratio"),
])
def test_values_outside_the_sensible_range_are_refused(tmp_path, old, new, key):
    path = _file(tmp_path, old, new)
    with pytest.raises(ParameterError) as exc:
        load_vehicle(path)
    message = str(exc.value)
    given = tomllib.loads(new)[new.split(" = ")[0]]  # the value as the file gives it
    for part in (str(path), key, repr(given), "sensible range", "[limits]"):
        assert part in message, message


@pytest.mark.parametrize("expression", ["c2 = 1e300 N*m/rad", "j3 = 1e-300 kg*m^2",
                                        "c7 *= 1e300"])
def test_modifications_outside_the_range_are_refused(expression):
    with pytest.raises(ModificationError) as exc:
        CAR.modify(expression)
    assert "sensible range" in str(exc.value) and expression in str(exc.value)


def test_widened_limits_then_lost_precision_is_an_error_not_zeros(tmp_path):
    path = _file(tmp_path, 'stiffness = "844.4 N*m/rad"', 'stiffness = "1e300 N*m/rad"',
                 prefix='[limits]\nstiffness = ["1e-6 N*m/rad", "1e301 N*m/rad"]\n\n')
    # the [limits] table must come after the top-level keys: move it to the end
    text = path.read_text()
    head, _, rest = text.partition("\n\n")
    path.write_text(rest + "\n" + head + "\n")
    car = load_vehicle(path)
    with pytest.raises(PrecisionError, match="double precision"):
        modal_analysis(car, 1)
    chain = car.simplified(1)
    with pytest.raises(PrecisionError):
        modal_sweep(chain, chain.stiffness[None, :], chain.inertia[None, :])
    with pytest.raises(PrecisionError):
        modal_sweep(chain, chain.stiffness[None, :], chain.inertia[None, :], backend="numpy")


def test_limits_in_the_file_are_validated(tmp_path):
    path = _file(tmp_path)
    path.write_text(path.read_text() + '\n[limits]\ninertia = ["1 kg*m^2", "0.1 kg*m^2"]\n')
    with pytest.raises(ParameterError, match="limits.inertia"):
        load_vehicle(path)


# -- messages ---------------------------------------------------------------------------------
def test_binary_and_non_utf8_files_give_one_line(tmp_path):
    binary = tmp_path / "car.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ParameterError, match="not a UTF-8 text file") as exc:
        load_vehicle(binary)
    assert "\n" not in str(exc.value) and str(binary) in str(exc.value)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(REFERENCE.read_text().replace("Holzwei", "Holzweiß").encode("latin-1",
                                                                                 "replace")
                      + "\n# Gr\u00f6\u00dfe\n".encode("latin-1"))
    with pytest.raises(ParameterError, match="UTF-8"):
        load_vehicle(latin)
    nul = tmp_path / "nul.toml"
    nul.write_bytes(b"name = 'x'\x00\n")
    with pytest.raises(ParameterError, match="not a text file|not valid TOML"):
        load_vehicle(nul)


def test_an_unknown_node_names_the_spring_and_the_node(tmp_path):
    path = _file(tmp_path, 'between = ["j4", "j5"]', 'between = ["j4", "j55"]')
    with pytest.raises(ParameterError) as exc:
        load_vehicle(path)
    message = str(exc.value)
    for part in ("springs.c4.between", "spring 'c4'", "'j55'", "unknown node", "j5"):
        assert part in message, message
    assert "massless" not in message


def test_an_undetermined_node_in_a_network_names_its_spring():
    with pytest.raises(Exception) as exc:
        Network([Inertia("a", 1.0), Spring("s1", "a", "b", 1.0), Spring("s2", "b", "ground", 1.0)])
    assert "spring 's1' and spring 's2' join node 'b'" in str(exc.value)


@pytest.mark.parametrize("expression", ["c2 *= nan", "c2 = nan N*m/rad", "c2 *= inf",
                                        "c2 = 2*NaN", "c2 *= 1e400"])
def test_non_finite_values_are_called_so(expression):
    with pytest.raises(ModificationError) as exc:
        CAR.modify(expression)
    assert "non-finite" in str(exc.value) and "unknown parameter" not in str(exc.value)


@pytest.mark.parametrize("expression", ["c2 /= 0", "c7 = c8/0"])
def test_division_by_zero_names_the_expression(expression):
    with pytest.raises(ModificationError) as exc:
        CAR.modify(expression)
    assert "division by zero" in str(exc.value) and repr(expression) in str(exc.value)


def test_an_unknown_stored_modification_lists_the_known_ones():
    with pytest.raises(ModificationError) as exc:
        CAR.modify("mod99")
    assert str(exc.value).startswith("unknown modification 'mod99'; known: mod1, mod2")


def test_messages_show_plain_numbers():
    with pytest.raises(ParameterError) as exc:
        CAR.with_values({"c2": np.float64(-3.5)})
    assert "np.float64" not in str(exc.value) and "-3.5" in str(exc.value)
    with pytest.raises(ParameterError) as exc:
        CAR.check_gear(np.int64(9))
    assert "np." not in str(exc.value)
    with pytest.raises(Exception) as exc:
        Network([Inertia("a", np.float64(-1.0))])
    assert "np.float64" not in str(exc.value)


# -- immutability of the cached built-in ---------------------------------------------------------
def test_the_cached_builtin_is_shared_and_cannot_be_changed():
    first, second = load_vehicle("reference-6cyl"), load_vehicle("reference-6cyl")
    assert first is second
    with pytest.raises(TypeError):
        first.values["c2"] = 1.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        first.name = "x"  # type: ignore[misc]
    modified = first.modify("c2*=2")
    assert modified is not first and load_vehicle("reference-6cyl")["c2"] == first["c2"]
    assert modified.simplified(1).stiffness[1] == pytest.approx(2 * first["c2"])


def test_the_between_process_cache_round_trips_and_survives_damage(tmp_path, monkeypatch):
    from drivetrain.vehicles import loader

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(loader, "_PARSED", {})
    fresh = load_vehicle("reference-6cyl")
    entries = list((tmp_path / "drivetrain" / "vehicles").glob("reference-6cyl-*.pickle"))
    assert len(entries) == 1
    monkeypatch.setattr(loader, "_PARSED", {})
    cached = load_vehicle("reference-6cyl")
    assert cached is not fresh and dict(cached.values) == dict(fresh.values)
    assert cached.topology == fresh.topology and dict(cached.info) == dict(fresh.info)
    np.testing.assert_array_equal(modal_analysis(cached, 5).frequencies_hz,
                                  modal_analysis(fresh, 5).frequencies_hz)
    with pytest.raises(TypeError):
        cached.values["c2"] = 1.0  # type: ignore[index]
    entries[0].write_bytes(b"damaged")
    monkeypatch.setattr(loader, "_PARSED", {})
    assert dict(load_vehicle("reference-6cyl").values) == dict(fresh.values)
    # another content (or parser source) gives another entry: never a stale vehicle
    raw = REFERENCE.read_bytes()
    assert (loader._disk_cache_file(REFERENCE, raw)
            != loader._disk_cache_file(REFERENCE, raw.replace(b"844.4", b"844.5")))


def test_two_environments_keep_their_own_cache_entries(tmp_path, monkeypatch):
    # a second venv (other pint or pydantic) sharing the user cache neither reads the first's
    # entry nor deletes it: each keeps its slot (concurrent runs evicted each other before)
    from importlib import metadata

    from drivetrain.vehicles import loader

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(loader, "_PARSED", {})
    load_vehicle("reference-6cyl")
    from drivetrain.io import parse_cache

    real = metadata.version
    monkeypatch.setattr(parse_cache.metadata, "version",
                        lambda dist: "0.0.0" if dist == "pint" else real(dist))
    monkeypatch.setattr(loader, "_PARSED", {})
    load_vehicle("reference-6cyl")
    entries = sorted((tmp_path / "drivetrain" / "vehicles").glob("reference-6cyl-*.pickle"))
    assert len(entries) == 2
    # an edit still replaces the entry of its own environment only
    raw = REFERENCE.read_bytes()
    assert (loader._disk_cache_file(REFERENCE, raw).name.rsplit("-", 1)[0]
            == loader._disk_cache_file(REFERENCE, raw.replace(b"844.4", b"844.5")).name
            .rsplit("-", 1)[0])


# -- light imports ------------------------------------------------------------------------------
def test_vehicles_and_modal_do_not_import_heavy_libraries():
    code = ("import sys, drivetrain.vehicles, drivetrain.modal\n"
            "heavy = [m for m in ('xarray', 'pandas', 'matplotlib', 'scipy.optimize') "
            "if m in sys.modules]\n"
            "print(','.join(heavy))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "", out.stdout


# -- the command line: exit code 2 and one line, or the right numbers ---------------------------
def _cli(*args: str):
    from typer.testing import CliRunner

    from drivetrain.cli import app

    return CliRunner().invoke(app, list(args))


def test_cli_reports_the_real_mode_of_a_tiny_inertia():
    result = _cli("modal", "--gear", "1", "--json", "--modify", "j1 = 1e-7 kg*m^2")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["rigid_body_modes"] == 0 and len(data["frequencies_hz"]) == 8
    assert data["frequencies_hz"][0] == pytest.approx(2.56, abs=0.01)
    assert "rigid body" not in [m["label"] for m in data["modes"]]


@pytest.mark.parametrize("args, words", [
    (("--modify", "c2=1e300 N*m/rad"), "sensible range"),
    (("--modify", "j3 = 1e-300 kg*m^2"), "sensible range"),
    (("--modify", "c2 *= nan"), "non-finite"),
    (("--modify", "c2 /= 0"), "division by zero in 'c2 /= 0'"),
    (("--modify", "mod99"), "unknown modification 'mod99'; known: mod1, mod2"),
])
def test_cli_bad_modifications_end_with_one_line(args, words):
    result = _cli("modal", "--json", *args)
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in result.output


def test_cli_binary_vehicle_file_ends_with_one_line(tmp_path):
    path = tmp_path / "car.toml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    result = _cli("modal", str(path))
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "UTF-8" in result.output and str(path.name) in result.output


@given(exponent=st.floats(-15.0, 15.0))
@settings(max_examples=60, deadline=None)
def test_the_stiffness_range_is_the_documented_one(exponent):
    value = 10.0**exponent
    inside = 1e-6 <= value <= 1e12  # the table in the schema docstring and the README
    try:
        CAR.with_values({"c4": value})
    except ParameterError as exc:
        assert not inside and "sensible range" in str(exc)
    else:
        assert inside
