"""jacketctl.studies.frequency_study: its objects are the CLI's JSON, the tables read back
exactly, the figure functions draw what they say, library errors are library exceptions."""

from __future__ import annotations

import csv
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from matplotlib.figure import Figure

from cli_run import run_json
from jacketctl.analysis import frequency as fr
from jacketctl.analysis import margin as delay
from jacketctl.controllers.loop import ClosedLoop
from jacketctl.controllers.seastate import SpectralError
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.io.jsonsafe import jsonable
from jacketctl.model.presets import resolve_platform, resolve_preset
from jacketctl.studies import frequency_study as fs

K = np.asarray(NAMED_GAINS["paper-sfc"], dtype=float)
FAST = {"points": 300, "frf_points": 40}


@pytest.fixture(scope="module")
def model():
    preset = resolve_preset("paper")
    return preset, resolve_platform(preset)


def _as_json(objs):
    return json.loads(json.dumps(jsonable(objs), allow_nan=False))


def test_study_objects_are_the_cli_json(capsys, tmp_path, model):
    preset, plat = model
    doc = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03,0.06", "--inputs",
                   "f1,eta", "--outputs", "floors,stroke", "--inline-frf", "--out",
                   str(tmp_path / "cli"), "--points", "300", "--frf-points", "40")
    rao = fs.rao_input(preset, plat)
    assert rao.warnings and "not calibrated" in rao.warnings[0]  # the placeholder jacket
    objs = fs.frequency_study(plat, K, [0.03, 0.06], outputs=["stroke", "floors"], forces=[1],
                              eta=rao, inline_frf=True, out=str(tmp_path / "lib"),
                              preset=preset, **FAST)
    got = _as_json(objs)
    for o in got:  # the same files, in the other folder
        o["files"] = [f.replace(str(tmp_path / "lib"), str(tmp_path / "cli")) for f in o["files"]]
    assert got == doc
    assert [list(o) for o in got] == [list(d) for d in doc]  # the key order too
    assert got[0]["outputs"] == ["floors", "stroke"] and got[1]["frf"] is None


def test_default_inputs_match_the_cli(capsys, model):
    preset, plat = model
    doc = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.02", "--points", "300",
                   "--frf-points", "40")
    objs = fs.frequency_study(plat, K, [0.02], preset=preset, **FAST)
    assert _as_json(objs) == doc
    assert doc[0]["inputs"] == ["f1", "f2"] and "frf" not in doc[0]


def test_frf_tables_round_trip(tmp_path, model):
    _, plat = model
    band = (0.1, 100.0)
    omega = np.geomspace(*band, 40)
    r = fs.delay_response(plat, K, 0.02, omega, outputs=["floors", "control"], band=band,
                          points=300)
    assert r.stability.stable and r.frf is not None
    files = fs.write_frf_tables(r.frf, str(tmp_path), 0.02)
    assert [f.rsplit("/", 1)[1] for f in files] == ["frf_tau0p02.csv", "frf_tau0p02.parquet"]
    with open(files[0], encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    chans = r.frf.channels()
    assert list(rows[0]) == ["omega_rad_s", *(f"{k}_{q}" for k in chans
                                              for q in ("gain", "phase_rad"))]
    assert len(rows) == 40
    # repr of every float: the CSV reads back bit for bit
    np.testing.assert_array_equal([float(x["omega_rad_s"]) for x in rows], omega)
    table = pq.read_table(files[1]).to_pydict()
    for k, h in chans.items():
        for col, want in ((f"{k}_gain", np.abs(h)), (f"{k}_phase_rad", np.angle(h))):
            np.testing.assert_array_equal([float(x[col]) for x in rows], want)
            np.testing.assert_array_equal(table[col], want)


def test_unstable_delay_has_no_frf(model):
    _, plat = model
    r = fs.delay_response(plat, K, 0.06, np.geomspace(0.1, 100, 8), outputs=["stroke"],
                          band=(0.1, 100.0), points=300)
    assert not r.stability.stable and r.frf is None
    assert all(p.peak_gain is None for p in r.peaks.values())


def test_loop_figures_draw_the_loop_transfer(model):
    _, plat = model
    A, B, _ = plat.matrices()
    band, taus = (0.2, 200.0), [0.0, 0.03]
    w = np.geomspace(*band, 4000)
    L = fr.loop_transfer(A, B, K, w)
    cross = delay.delay_analysis(A, B, K, tau_max=0.05, max_crossings=0).crossing_frequencies
    fig = fs.loop_bode_figure(plat, K, taus, band)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    mag, ph = fig.axes
    np.testing.assert_allclose(mag.lines[0].get_ydata(), np.abs(L), rtol=1e-12)
    assert [ln.get_xdata()[0] for ln in mag.lines[2:]] == pytest.approx(list(cross))
    # the phase of L e^{-j w tau} at each delay (the delay's lag w tau), then the lag alone
    phase = [ln for ln in ph.lines if len(ln.get_xdata()) == 4000]
    assert len(phase) == len(taus) + 1
    lag = np.degrees(np.unwrap(np.angle(L * np.exp(-1j * w * 0.03)))
                     - np.unwrap(np.angle(L)))
    np.testing.assert_allclose(phase[1].get_ydata() - phase[0].get_ydata(), lag, atol=1e-9)
    np.testing.assert_allclose(phase[2].get_ydata(), -np.degrees(w * 0.03), rtol=1e-12)
    nyq = fs.loop_nyquist_figure(plat, K, taus, band)
    (ax,) = nyq.axes
    circle = ax.lines[0]
    assert np.hypot(circle.get_xdata(), circle.get_ydata()) == pytest.approx(1.0)
    Ld = L * np.exp(-1j * w * 0.03)
    np.testing.assert_allclose(ax.lines[3].get_xdata(), Ld.real, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ax.lines[3].get_ydata(), Ld.imag, rtol=1e-12, atol=1e-15)
    assert list(ax.lines[-1].get_xdata()) == [1.0]  # the critical point +1


def test_frf_and_rao_figures(model):
    preset, plat = model
    A, B, D = plat.matrices()
    band, taus = (0.2, 200.0), [0.02, 0.06]
    omega = np.geomspace(*band, 30)
    rao = fs.rao_input(preset, plat)
    rs = [fs.delay_response(plat, K, t, omega, outputs=["floors", "control"], eta=rao,
                            band=band, points=300) for t in taus]
    frfs = [r.frf for r in rs]
    assert frfs[1] is None
    fig = fs.frf_figure(plat, K, taus, frfs, omega, outputs=["floors", "control"])
    n_floor = plat.output_matrix().shape[0]
    assert len(fig.axes) == n_floor  # floors[i]<-f1 only: control is not drawn
    unc = fr.frequency_response(A, B, D, np.zeros_like(K), 0.0, omega,
                                C=plat.output_matrix(), s=plat.stroke_vector(),
                                outputs=["floors"])
    for i, ax in enumerate(fig.axes):
        assert len(ax.lines) == 2  # uncontrolled, tau = 0.02 (0.06 is unstable)
        np.testing.assert_allclose(ax.lines[0].get_ydata(),
                                   np.abs(unc.channels()[f"floors[{i}]<-f1"]), rtol=1e-12)
        np.testing.assert_allclose(ax.lines[1].get_ydata(),
                                   np.abs(frfs[0].channels()[f"floors[{i}]<-f1"]), rtol=1e-12)
    assert "0.06" in fig.axes[0].get_title()
    rfig = fs.rao_figure(taus, frfs, omega)
    assert len(rfig.axes) == n_floor
    np.testing.assert_allclose(rfig.axes[0].lines[0].get_ydata(),
                               np.abs(frfs[0].channels()["floors[0]<-eta"]), rtol=1e-12)
    with pytest.raises(ValueError, match="eta"):
        fs.rao_figure(taus, [None, None], omega)


def test_root_locus_marks_the_exact_switches(model, tmp_path):
    _, plat = model
    A, B, _ = plat.matrices()
    fig = fs.root_locus_figure(plat, K, [0.03], grid_points=7)
    (ax,) = fig.axes
    full = delay.delay_analysis(A, B, K, tau_max=1.5 * 0.0444216626, max_crossings=50)
    marks = [ln.get_xdata()[0] for ln in ax.lines if ln.get_linestyle() == "--"]
    assert marks == pytest.approx([c.tau for c in full.crossings])
    assert marks[0] == pytest.approx(0.0444216626, rel=1e-8)  # the delay margin
    assert len([ln for ln in ax.lines if ln.get_marker() == "."]) == 7
    path = fs.save_figure(fig, str(tmp_path), "roots.png")
    assert open(path, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_frequency_figures_of_the_control_force_alone(tmp_path, model):
    _, plat = model
    omega = np.geomspace(0.2, 200.0, 20)
    r = fs.delay_response(plat, K, 0.02, omega, outputs=["control"], band=(0.2, 200.0),
                          points=300)
    files = fs.frequency_figures(plat, K, [0.02], [r.frf], omega, str(tmp_path),
                                 outputs=["control"])
    assert [f.rsplit("/", 1)[1] for f in files] == ["freq_bode.png", "freq_nyquist.png",
                                                    "freq_roots.png"]


@pytest.mark.parametrize("kw,msg", [
    ({"taus": [-0.1]}, "taus"),
    ({"taus": [0.01, 0.01]}, "repeated"),
    ({"taus": []}, "taus"),
    ({"outputs": ["floors", "wave"]}, "outputs"),
    ({"forces": [3]}, "forces"),
    ({"forces": [1, 1]}, "forces"),
    ({"forces": []}, "forces"),
    ({"points": 3}, "points"),
    ({"frf_points": 1}, "frf_points"),
    ({"band": (5.0, 1.0)}, "band"),
    ({"K": [1.0, 2.0]}, "K"),
])
def test_bad_arguments_are_value_errors(model, kw, msg):
    _, plat = model
    args = {"K": K, "taus": [0.01], **kw}
    with pytest.raises(ValueError, match=msg):
        fs.frequency_study(plat, args.pop("K"), args.pop("taus"), **args)


def test_rao_input_errors(model):
    preset, plat = model
    with pytest.raises(ValueError):
        fs.rao_input(preset, plat, sea="jonswap:hs=4:tp=9", wave="wave")
    with pytest.raises(ValueError):
        fs.rao_input(preset, plat, sea="jonswap:hs=4")  # no tp
    with pytest.raises(ValueError, match="expected wave"):
        fs.rao_input(preset, plat, wave="harmonic:1:1:1")
    sea = fs.rao_input(preset, plat, sea="sea:jonswap:hs=4:tp=9")
    assert sea.label == "sea jonswap:hs=4:tp=9" and sea.sea is not None


def test_failing_sea_linearisation_raises_where_stable(model, monkeypatch):
    preset, plat = model
    rao = fs.rao_input(preset, plat, sea="jonswap:hs=4:tp=9")

    def fails(self, sea=None, base=None):
        raise SpectralError("did not converge")

    monkeypatch.setattr(ClosedLoop, "elevation_input", fails)
    with pytest.raises(SpectralError, match="did not converge"):
        fs.frequency_study(plat, K, [0.03], forces=[], eta=rao, **FAST)
