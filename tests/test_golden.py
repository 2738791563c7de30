"""The golden vectors: the reference and the fast path reproduce them, and the port check
names the first stage, case, array and index that differ."""

from __future__ import annotations

import re

import numpy as np
import pytest
from click.testing import CliRunner

from plants import PLANTS, plant
from ssffao.cli import main as cli_main
from ssffao.porting import golden as G
from ssffao.reference.combine import ambient_obscurance as reference_ao

CASES = list(G.CASES)


@pytest.fixture(scope="module")
def recorded():
    return {c: G.record(*G.case_inputs(c)) for c in CASES}


def test_the_data_is_small_and_complete():
    files = sorted(p.name for p in G.DATA_DIR.iterdir())
    assert files == sorted([f"{c}.npz" for c in CASES] + ["manifest.json"])
    # (1.36 MB: ten cases with the bent normals, their moments, the far field's
    # per-sample arrays and the proxy of every orientation, 2026-12-24)
    assert sum(p.stat().st_size for p in G.DATA_DIR.iterdir()) < 1_500_000
    m = G.load_manifest()
    assert set(m["cases"]) == set(CASES)
    for c in CASES:
        stored = G.load(c)
        assert set(m["cases"][c]["arrays"]) == set(stored)
        for k, meta in m["cases"][c]["arrays"].items():
            assert list(stored[k].shape) == meta["shape"] and str(stored[k].dtype) == meta["dtype"]


@pytest.mark.parametrize("case", CASES)
def test_the_reference_reproduces_the_golden_vectors(case, recorded):
    assert G.check_arrays(case, recorded[case]) == []
    stored = G.load(case)
    np.testing.assert_array_equal(recorded[case]["depth"], stored["depth"])
    np.testing.assert_allclose(recorded[case]["normals"], stored["normals"], atol=1e-15)


@pytest.mark.parametrize("case", CASES)
def test_the_stored_inputs_give_the_same_vectors(case):
    g, s = G.stored_inputs(case)
    assert G.check_arrays(case, G.record(g, s)) == []


@pytest.mark.parametrize("case", CASES)
def test_the_recorder_agrees_with_the_reference_entry_point(case, recorded):
    g, s = G.case_inputs(case)
    res = reference_ao(g, s)
    np.testing.assert_allclose(recorded[case]["ao"], res.obscurance, rtol=0, atol=1e-15)
    np.testing.assert_allclose(recorded[case]["ao_far"], res.far, rtol=0, atol=1e-14)


def test_the_cases_are_not_trivial(recorded):
    # every case but the plane has real occlusion (a check that cannot fail on A = 0)
    for c in CASES:
        top = recorded[c]["ao"].max()
        assert (top < 1e-3) if c == "plane" else (top > 0.2), (c, top)
    assert all(recorded[c]["proxy_k0"][0] < 0 for c in CASES)   # negative first bins


@pytest.mark.parametrize("case", CASES)
def test_the_fast_path_reproduces_the_golden_vectors(case):
    g, s = G.case_inputs(case)
    assert G.check_arrays(case, G.fast_arrays(g, s)) == []


def _perturbed(arrays, key, index, delta):
    out = {k: np.array(v, copy=True) for k, v in arrays.items()}
    out[key][index] += delta
    return out


def test_a_zeroed_output_fails(recorded):
    arrays = dict(recorded["step"], ao=np.zeros_like(recorded["step"]["ao"]))
    problems = G.check_arrays("step", arrays)
    assert len(problems) == 1
    assert "'6 combination'" in problems[0] and "'ao'" in problems[0]


def test_the_first_failing_stage_comes_first(recorded):
    a = recorded["sky_edge"]
    bad = _perturbed(a, "integral", (2, 7), 1e-6)
    bad = _perturbed(bad, "ao", (4, 4), 1e-3)
    bad = _perturbed(bad, "proxy1_sums", (3, 1, 0), 1e-7)
    problems = G.check_arrays("sky_edge", bad)
    assert [p.split("stage ")[1].split(",")[0] for p in problems] == [
        "'4 proxy'", "'5 far field'", "'6 combination'"]
    assert "first at index (3, 1, 0)" in problems[0] and "'proxy1_sums'" in problems[0]
    assert "first at index (2, 7)" in problems[1]


def test_invalid_bins_are_not_compared_but_their_flags_are(recorded):
    a = recorded["plane"]
    valid = a["proxy0_valid"]
    i, k = np.argwhere(~valid)[0]
    assert G.check_arrays("plane", _perturbed(a, "proxy0_points", (i, k, 0), 5.0)) == []
    flipped = dict(a, proxy0_valid=valid ^ (np.arange(valid.size).reshape(valid.shape) == 0))
    assert "'proxy0_valid'" in G.check_arrays("plane", flipped)[0]


def test_missing_ao_unknown_names_and_shapes_are_reported(recorded):
    a = dict(recorded["pit"])
    del a["ao"]
    assert any("'ao' is required" in p for p in G.check_arrays("pit", a))
    assert any("unknown arrays ['extra']" in p
               for p in G.check_arrays("pit", dict(recorded["pit"], extra=np.zeros(1))))
    short = dict(recorded["pit"], weights=recorded["pit"]["weights"][:, :-1])
    assert "shape" in G.check_arrays("pit", short)[0]


def test_the_command_line_check(tmp_path, recorded, capsys):
    for c in CASES:
        np.savez(tmp_path / f"{c}.npz", **{k: v for k, v in recorded[c].items()
                                           if k not in ("depth", "normals")})
    assert G.main(["--check", str(tmp_path)]) == 0
    assert "OK" in capsys.readouterr().out
    a = recorded["ortho_bumps"]
    np.savez(tmp_path / "ortho_bumps.npz", **_perturbed(a, "frame_s", (5, 9), 1e-6))
    assert G.main(["--check", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "'ortho_bumps'" in out and "'frame_s'" in out
    (tmp_path / "pit.npz").unlink()
    assert G.main(["--check", str(tmp_path), "--case", "pit"]) == 1
    assert "missing" in capsys.readouterr().out


def test_write_is_deterministic(tmp_path):
    G.write(tmp_path, cases=["pit"])
    new = G.load("pit", tmp_path)
    assert G.check_arrays("pit", new) == []
    assert G.load_manifest(tmp_path)["cases"]["pit"] == G.load_manifest()["cases"]["pit"]


def test_the_vectors_cli_exports_and_checks(tmp_path):
    """`ssffao vectors export` writes a set that `ssffao vectors check` accepts, and a
    port whose AO is zeroed fails with the case and array named."""
    runner = CliRunner()
    main = cli_main
    gold = tmp_path / "gold"
    r = runner.invoke(main, ["vectors", "export", str(gold), "--case", "plane"])
    assert r.exit_code == 0, r.output
    assert (gold / "manifest.json").is_file() and (gold / "plane.npz").is_file()
    r = runner.invoke(main, ["vectors", "check", str(gold), str(gold), "--case", "plane"])
    assert r.exit_code == 0, r.output
    port = tmp_path / "port"
    port.mkdir()
    with np.load(gold / "plane.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["ao"] = np.zeros_like(arrays["ao"])
    np.savez(port / "plane.npz", **arrays)
    r = runner.invoke(main, ["vectors", "check", str(gold), str(port), "--case", "plane"])
    assert r.exit_code == 1
    assert "case 'plane', stage '6 combination', array 'ao'" in r.output
    r = runner.invoke(main, ["vectors", "check", str(port), str(port)])
    assert r.exit_code != 0 and "no manifest.json" in r.output


def test_the_vectors_commands_take_the_output_flags(tmp_path):
    """`-q` prints nothing on success, `--json` one object on stdout (the problems in it
    on failure, exit 1), like every other command."""
    import json
    runner = CliRunner()
    gold = tmp_path / "gold"
    r = runner.invoke(cli_main, ["vectors", "export", str(gold), "--case", "pit", "-q"])
    assert r.exit_code == 0 and r.stdout == "" and r.stderr == ""
    r = runner.invoke(cli_main, ["vectors", "export", str(gold), "--case", "pit", "--json"])
    assert json.loads(r.stdout) == {"folder": str(gold), "cases": ["pit"]}
    r = runner.invoke(cli_main, ["vectors", "check", str(gold), str(gold), "--case", "pit",
                                 "--json", "--no-progress"])
    assert r.exit_code == 0 and json.loads(r.stdout) == {"ok": True, "cases": ["pit"],
                                                         "problems": []}
    r = runner.invoke(cli_main, ["vectors", "check", str(gold), str(gold), "--case", "pit",
                                 "-q"])
    assert r.exit_code == 0 and r.stdout == ""
    port = tmp_path / "port"
    port.mkdir()
    with np.load(gold / "pit.npz") as z:
        arrays = {k: z[k] for k in z.files}
    np.savez(port / "pit.npz", **dict(arrays, ao=np.zeros_like(arrays["ao"])))
    r = runner.invoke(cli_main, ["vectors", "check", str(gold), str(port), "--case", "pit",
                                 "--json"])
    out = json.loads(r.stdout)
    assert r.exit_code == 1 and out["ok"] is False and len(out["problems"]) == 1
    assert "array 'ao'" in out["problems"][0] and r.stderr == ""


# -- planted porting bugs -----------------------------------------------------------------

@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    gold = tmp_path_factory.mktemp("gold")
    r = CliRunner().invoke(cli_main, ["vectors", "export", str(gold)])
    assert r.exit_code == 0, r.output
    return gold


def _write_port(gold, port):
    """What a port does: read each case's inputs from ``gold``, run every stage (here the
    reference, with whatever is planted) and write its arrays to ``port/<case>.npz``."""
    port.mkdir()
    for case in G.load_manifest(gold)["cases"]:
        arrays = G.record(*G.stored_inputs(case, gold))
        np.savez(port / f"{case}.npz",
                 **{k: v for k, v in arrays.items() if k not in ("depth", "normals")})


_PROBLEM = re.compile(r"^case '([^']+)', stage '([^']+)', array '[^']+': \d+ of \d+ entries "
                      r"differ .*; first at index \([\d, ]+\): port .+ vs reference .+$")


@pytest.mark.parametrize("bug", list(PLANTS))
def test_a_planted_porting_bug_is_named_at_its_first_stage(bug, exported, tmp_path,
                                                           monkeypatch):
    """Each bug of docs/ALGORITHM.md 13's table, planted in the reference that computes a
    port's outputs: `ssffao vectors check` exits 1, and for every case that sees the bug
    its first problem names the stage where the bug first shows."""
    sites, expected = PLANTS[bug]
    for site in sites:
        plant(monkeypatch, *site)
    _write_port(exported, tmp_path / "port")
    monkeypatch.undo()
    r = CliRunner().invoke(cli_main, ["vectors", "check", str(exported), str(tmp_path / "port")])
    caught = {c: s for c, s in expected.items() if s}
    if not caught:
        assert r.exit_code == 0 and r.stderr == "", r.output
        return
    assert r.exit_code == 1, r.output
    head, *lines = r.stderr.splitlines()
    assert head.startswith("FAIL: ")
    first = {}
    for line in lines:
        m = _PROBLEM.match(line.strip())
        assert m, line
        first.setdefault(m[1], m[2])
    assert first == caught
    order = list(G.load_manifest(exported)["cases"])
    assert _PROBLEM.match(lines[0].strip())[1] == min(caught, key=order.index)



# -- the far field's per-sample arrays ----------------------------------------------------

@pytest.mark.parametrize("case", ["colonnade", "sky_edge", "ortho_views2", "unit_bins"])
def test_the_scalar_receiver_takes_the_golden_samples(case):
    """The per-receiver form a port translates (``reference.one_receiver``) takes the
    stored far-field samples one by one: the same count, level, bin, window validity,
    sample point and running integral, for a spread of receivers and every direction."""
    from ssffao.reference import one_receiver as O
    g, s = G.stored_inputs(case)
    exp = G.load(case)
    proxies = O.proxies_for(g, s)
    starts = np.r_[0, np.cumsum(exp["far_count"].ravel())]
    n_rec = exp["far_count"].shape[1]
    for i in np.linspace(0, n_rec - 1, 6).round().astype(int):
        trace = {}
        O.receiver_obscurance(g, s, row=int(exp["rec_rows"][i]), col=int(exp["rec_cols"][i]),
                              proxies=proxies, trace=trace)
        for j in range(s.directions):
            got = trace.get(j, [])
            lo = starts[j * n_rec + i]
            assert len(got) == exp["far_count"][j, i], (j, i)
            for t, (lev, k, sample, ok, integral) in enumerate(got):
                assert (lev, k, ok) == (exp["far_level"][lo + t], exp["far_bin"][lo + t],
                                        exp["far_valid"][lo + t]), (j, i, t)
                if ok:
                    np.testing.assert_allclose(sample, exp["far_point"][lo + t], atol=1e-12)
                assert abs(integral - exp["far_integral"][lo + t]) < 1e-12, (j, i, t)


def test_the_samples_have_every_kind():
    """The stored samples include coarse levels, negative bins, windows without data and
    split bins (a sample of a level below its neighbours'), so a port's schedule is tested
    beyond level 0."""
    levels, negative, empty, split = set(), 0, 0, 0
    for c in CASES:
        a = G.load(c)
        levels |= set(a["far_level"].tolist())
        negative += int((a["far_bin"] < 0).sum())
        empty += int((~a["far_valid"]).sum())
        lv = a["far_level"]
        split += int(((lv[1:-1] < lv[:-2]) & (lv[1:-1] < lv[2:])).sum())
    assert max(levels) >= 3 and negative > 0 and empty > 0 and split > 0, (
        levels, negative, empty, split)


def test_a_wrong_sample_is_named_by_direction_receiver_and_rank(recorded):
    a = recorded["colonnade"]
    j, i = 5, 40
    t0 = int(np.r_[0, np.cumsum(a["far_count"].ravel())][j * a["far_count"].shape[1] + i])
    bad = _perturbed(a, "far_bin", (t0 + 2,), 1)
    bad = _perturbed(bad, "integral", (j, i), 1e-3)
    problems = G.check_arrays("colonnade", bad)
    assert "stage '5a far-field samples', array 'far_bin'" in problems[0]
    assert (f"(half-direction j={j}, receiver {i} at row {int(a['rec_rows'][i])}, "
            f"col {int(a['rec_cols'][i])}, its far-field sample 2)") in problems[0]
    assert "'5 far field'" in problems[1]
    short = dict(a, far_count=a["far_count"].copy())
    short["far_count"][j, i] -= 1
    assert "array 'far_count'" in G.check_arrays("colonnade", short)[0]
    assert f"first at index ({j}, {i})" in G.check_arrays("colonnade", short)[0]


def test_every_orientation_is_stored_and_checked(recorded):
    """The proxy of every orientation is stored (``k = 3`` unprefixed, the others as
    ``k{K}_...``), the fast path reproduces all of them, and a wrong bin of an axis-aligned
    orientation is named by its prefixed array, in pipeline order by orientation."""
    a = recorded["step"]
    for k in (0, 1, 2):
        assert f"k{k}_grid" in a and f"k{k}_proxy0_points" in a
    assert a["k0_grid"][0] == 0 and a["grid"][0] < 0      # alpha = 0: lines from row 0
    i, b = np.argwhere(a["k0_proxy1_valid"])[0]
    bad = _perturbed(a, "k2_proxy0_sums", (3, 2, 1), 1e-6)
    bad = _perturbed(bad, "k0_proxy1_points", (i, b, 1), 1e-6)
    problems = G.check_arrays("step", bad)
    assert "array 'k0_proxy1_points'" in problems[0] and "'4 proxy'" in problems[0]
    assert "array 'k2_proxy0_sums'" in problems[1]
    m = G.load_manifest()["cases"]["step"]["arrays"]
    assert m["k0_proxy1_valid"]["atol"] == 0 and m["k0_proxy1_points"]["atol"] > 0
