"""Measured channels from CSV and MDF4, resampling and the comparison figures (Figure 5)."""

from __future__ import annotations

import numpy as np
import pytest

from drivetrain.analysis.comparison import compare_to_measurement
from drivetrain.errors import ParameterError
from drivetrain.io.measurements import Channel, load_channel, load_measurement
from drivetrain.simulation import TorqueInput
from simulation import signals as sig

G_N = 9.80665  # standard gravity [m/s^2], 3rd CGPM (1901)


def _write_mdf(path, channels):
    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    mdf.append([Signal(samples=v, timestamps=t, name=n, unit=u) for n, (t, v, u) in
                channels.items()])
    mdf.save(str(path), overwrite=True)
    mdf.close()


def test_mdf4_round_trip_with_own_time_bases(tmp_path):
    t1 = np.arange(0.0, 1.0, 1e-3)
    t2 = np.arange(0.0, 1.0, 1e-2)
    path = tmp_path / "run.mf4"
    _write_mdf(path, {"a_x": (t1, np.sin(t1), "m/s^2")})
    from asammdf import MDF, Signal

    mdf = MDF(str(path))
    mdf.append([Signal(samples=2 * t2, timestamps=t2, name="Teng", unit="N*m")])
    mdf.save(str(path), overwrite=True)
    mdf.close()
    channels = load_measurement(path)
    assert set(channels) >= {"a_x", "Teng"}
    assert np.array_equal(channels["a_x"].time, t1)
    assert np.array_equal(channels["a_x"].values, np.sin(t1))
    assert channels["Teng"].unit == "N*m"
    tq = TorqueInput.from_file(path, "Teng")
    assert np.allclose(tq(0.5), 1.0)
    with pytest.raises(ParameterError, match="no channel 'nope'"):
        load_channel(path, "nope")


def test_csv_channels_and_resampling(tmp_path):
    path = tmp_path / "m.csv"
    t = np.linspace(0.0, 1.0, 11)
    path.write_text("t [s];acc [m/s^2]\n" + "\n".join(f"{a};{2 * a}" for a in t))
    ch = load_measurement(path)["acc"]
    assert ch.unit == "m/s^2"
    assert np.allclose(ch.resample([0.05, 0.5, 2.0])[:2], [0.1, 1.0])
    assert np.isnan(ch.resample([2.0])[0])


def test_comparison_figures_of_a_known_difference(tip_in):
    """The 'measurement' is the simulation scaled by 1.1 and stretched in time by 1.05: the RMS
    error is 0.1 RMS(a) on a pure scaling, and the shuffle frequency and amplitude errors come
    out as the stretch and the scale."""
    t = tip_in.time
    a = tip_in["acceleration"].values
    scaled = compare_to_measurement(tip_in, (t, 1.1 * a), align=False)
    expected_rms = 0.1 * np.sqrt(np.mean(a**2))
    assert scaled.figures["rms_error"] == pytest.approx(expected_rms, rel=1e-9)
    assert scaled.figures["amplitude_error"] == pytest.approx(1 / 1.1 - 1, rel=1e-6)
    t0 = 0.5
    stretched = compare_to_measurement(tip_in, (t0 + 1.05 * (t - t0), a))
    assert stretched.figures["frequency_error"] == pytest.approx(1.05 - 1, abs=5e-3)
    fig = stretched.plot()
    assert fig.axes


def test_alignment_of_an_undelayed_copy_is_zero(tip_in):
    """The same signal, scaled: the correlation peak is symmetric about lag 0."""
    t = tip_in.time
    comp = compare_to_measurement(tip_in, (t, 1.1 * tip_in["acceleration"].values))
    assert abs(comp.shift) < 1e-9
    assert comp.dataset.attrs["correlation"] == pytest.approx(1.0, abs=1e-9)


def test_csv_header_units_converted_by_hand(tmp_path):
    """1 g = 9.80665 m/s^2, 36 km/h = 10 m/s, 60 rpm = 2 pi rad/s, 0.15 kN*m = 150 N*m,
    'Nm' is the newton metre, the time in ms."""
    path = tmp_path / "run.csv"
    path.write_text("t [ms];acc [g];v [km/h];n [rpm];tq [kN*m];tq2 [Nm]\n"
                    "0;1;36;60;0.15;7\n500;-0.5;72;120;0.3;8\n1000;0;0;0;0;9\n")
    ch = load_measurement(path)
    assert np.array_equal(ch["acc"].time, [0.0, 0.5, 1.0])
    assert np.allclose(ch["acc"].to("m/s^2").values, [G_N, -0.5 * G_N, 0.0], rtol=1e-15)
    assert np.allclose(ch["v"].to("m/s").values, [10.0, 20.0, 0.0])
    assert np.allclose(ch["n"].to("rad/s").values, [2 * np.pi, 4 * np.pi, 0.0])
    assert np.allclose(ch["tq"].to("N*m").values, [150.0, 300.0, 0.0])
    assert np.allclose(ch["tq2"].to("N*m").values, [7.0, 8.0, 9.0])
    assert "standard gravity" in ch["acc"].to("m/s^2").notes[0]


def test_time_named_in_milliseconds(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("time_ms,acc [m/s^2]\n0,1\n250,2\n")
    assert np.array_equal(load_measurement(path)["acc"].time, [0.0, 0.25])


def test_incompatible_unit_is_refused_in_one_line(tmp_path):
    """A torque column compared as an acceleration: the file, the column, the unit found and
    the unit expected, on one line."""
    path = tmp_path / "run.csv"
    path.write_text("time,tq [N*m]\n0,1\n1,2\n")
    ch = load_measurement(path)["tq"]
    with pytest.raises(ParameterError) as info:
        ch.to("m/s^2")
    msg = str(info.value)
    assert "\n" not in msg
    for part in (str(path), "'tq'", "'N*m'", "m/s^2", "torque", "acceleration"):
        assert part in msg
    bad = tmp_path / "bad.csv"
    bad.write_text("time,acc [m/s^2/zz]\n0,1\n1,2\n")
    with pytest.raises(ParameterError, match="cannot convert the unit 'm/s\\^2/zz'"):
        load_measurement(bad)["acc"].to("m/s^2")


def test_gram_is_not_standard_gravity_outside_accelerations(tmp_path):
    """'g' is the standard gravity only where an acceleration is expected; as a mass it is the
    gram (1 g = 1e-3 kg)."""
    ch = Channel("m", np.array([0.0, 1.0]), np.array([5.0, 6.0]), "g", "<test>")
    assert np.allclose(ch.to("kg").values, [5e-3, 6e-3])
    with pytest.raises(ParameterError, match="cannot convert the unit 'g'"):
        ch.to("N*m")


def test_column_without_unit_is_taken_as_si_and_says_so(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("time,acc\n0,1.5\n1,2.5\n")
    ch = load_measurement(path)["acc"].to("m/s^2")
    assert np.array_equal(ch.values, [1.5, 2.5])
    assert ch.notes == ("'time' states no unit: taken as s (SI)",
                        "'acc' states no unit: taken as m/s^2 (SI)")


@pytest.mark.parametrize("text,where", [
    ("t;acc [g]\n0,000;0,1\n0,001;0,2\n", "key 't'"),
    ("time,acc\n0,001,0,5\n0,002,0,6\n", "line 2 has 4"),
])
def test_decimal_comma_is_reported_as_such(tmp_path, text, where):
    path = tmp_path / "run.csv"
    path.write_text(text)
    with pytest.raises(ParameterError, match="decimal comma") as info:
        load_measurement(path)
    assert where in str(info.value) and str(path) in str(info.value)


def test_decimal_comma_is_read_when_asked(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("t [ms];acc [g]\n0;0,5\n2,5;-1,25\n")
    ch = load_measurement(path, decimal=",")["acc"]
    assert np.array_equal(ch.time, [0.0, 0.0025])
    assert np.allclose(ch.to("m/s^2").values, [0.5 * G_N, -1.25 * G_N])


def test_text_in_a_number_column_names_the_row(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("time,acc\n0,1\n1,n/a\n2,3\n")
    with pytest.raises(ParameterError, match="data row 2 holds 'n/a'"):
        load_measurement(path)
    path.write_text("time,acc,comment\n0,1,start\n1,2,\n")
    assert np.array_equal(load_measurement(path, ["acc"])["acc"].values, [1.0, 2.0])


def test_binary_file_is_not_read_as_csv(tmp_path):
    path = tmp_path / "run.csv"
    path.write_bytes(b"\x89HDF\r\n\x1a\n\x00\x00\x00")
    with pytest.raises(ParameterError, match="binary file"):
        load_measurement(path)


def test_mdf4_channel_units_converted_and_refused(tmp_path):
    t = np.arange(0.0, 1.0, 1e-2)
    path = tmp_path / "run.mf4"
    _write_mdf(path, {"a_x": (t, 0.1 * np.sin(t), "g"), "Teng": (t, 100 + t, "N*m")})
    channels = load_measurement(path)
    a = channels["a_x"].to("m/s^2")
    assert np.allclose(a.values, G_N * 0.1 * np.sin(t), rtol=1e-12)
    with pytest.raises(ParameterError) as info:
        channels["Teng"].to("m/s^2")
    for part in (str(path), "'Teng'", "'N*m'", "m/s^2"):
        assert part in str(info.value)


def test_comparison_converts_the_measured_unit(tmp_path):
    """The synthetic tip-in measured in g, with no delay: after the conversion the
    peak-to-peak agrees (without it, it would be off by the factor 9.80665)."""
    sim = sig.simulation_result()
    t = sim.time
    path = tmp_path / "run.csv"
    sig.write_csv(path, t, sig.acceleration(t), "time [s],acc [g]", value_scale=1 / G_N)
    comp = compare_to_measurement(sim, load_measurement(path)["acc"])
    assert comp.figures["amplitude_meas"] == pytest.approx(sig.PEAK_TO_PEAK, rel=1e-6)
    assert abs(comp.figures["amplitude_error"]) < 1e-6
    frame = comp.table()
    assert frame.loc["first peak-to-peak", "unit"] == "m/s^2"
    assert frame.loc["first peak-to-peak", "measured"] == pytest.approx(sig.PEAK_TO_PEAK,
                                                                        rel=1e-6)
    assert list(comp.to_dataframe().columns) == ["simulated", "measured", "error"]
    import xarray as xr

    with xr.open_dataset(comp.to_netcdf(tmp_path / "comparison.nc")) as saved:
        assert saved.attrs["measured_unit"] == "g" and saved.attrs["shift_s"] == comp.shift
    with pytest.raises(ParameterError, match="torque"):
        compare_to_measurement(sim, Channel("tq", t, t, "N*m", "x.csv"))


def test_mdf4_channel_in_two_groups_is_read_from_the_first(tmp_path):
    from asammdf import MDF, Signal

    t = np.arange(0.0, 1.0, 1e-2)
    path = tmp_path / "run.mf4"
    mdf = MDF(version="4.10")
    mdf.append([Signal(np.sin(t), t, name="a_x", unit="m/s^2")])
    mdf.append([Signal(np.cos(t), t, name="a_x", unit="m/s^2")])
    mdf.save(str(path), overwrite=True)
    mdf.close()
    channels = load_measurement(path)
    assert list(channels) == ["a_x"]  # the time master channels are no measured channels
    assert np.array_equal(channels["a_x"].values, np.sin(t))
    assert "2 channel groups" in channels["a_x"].notes[0]


def test_units_in_a_second_header_line(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("time;acc;v\n[ms];[g];km/h\n0;1;36\n500;2;72\n")
    ch = load_measurement(path)
    assert np.array_equal(ch["acc"].time, [0.0, 0.5])
    assert np.allclose(ch["acc"].to("m/s^2").values, [G_N, 2 * G_N])
    assert np.allclose(ch["v"].to("m/s").values, [10.0, 20.0])
