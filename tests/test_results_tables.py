"""scripts/results_tables.py: markdown tables of evaluate.py runs, checked against direct sums."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from tactile_scripts import results_tables as rt

FIELDS = ["policy", "object", "seed", "noise", "step", "chamfer_norm", "hausdorff_norm"]


def _write_runs(folder: Path, curves: dict[tuple[str, str, int], np.ndarray]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for (pol, obj, seed), c in curves.items():
            for step, v in enumerate(c):
                w.writerow(
                    {
                        "policy": pol,
                        "object": obj,
                        "seed": seed,
                        "noise": 0.0,
                        "step": step,
                        "chamfer_norm": v,
                        "hausdorff_norm": 10 * v,
                    }
                )
    return folder


@pytest.fixture()
def runs(tmp_path: Path) -> tuple[Path, Path, dict]:
    rng = np.random.default_rng(0)
    curves = {}
    for seed in range(3):
        start = 0.05 + 0.01 * seed
        curves[("ref", "../meshes/bunny.obj", seed)] = np.linspace(start, 0.02, 51)
        curves[("fast", "../meshes/bunny.obj", seed)] = np.linspace(start, 0.011, 51)
        curves[("rand", "../meshes/bunny.obj", seed)] = start - 0.0001 * rng.random(51)
    slow = {("oracle", "../meshes/bunny.obj", s): np.linspace(0.05, 0.001, 21) for s in range(3)}
    a = _write_runs(tmp_path / "a", curves)
    b = _write_runs(tmp_path / "b", slow)
    return a, b, {**curves, **slow}


def test_cells_are_mean_and_std_over_seeds(runs) -> None:
    a, b, curves = runs
    loaded = rt.load_runs([a, b])
    assert set(loaded) == {
        ("ref", "bunny"),
        ("fast", "bunny"),
        ("rand", "bunny"),
        ("oracle", "bunny"),
    }
    table = rt.metric_table(loaded, "chamfer_norm", [0, 10, 50])
    vals = np.array([curves[("fast", "../meshes/bunny.obj", s)][10] for s in range(3)])
    assert f"{vals.mean():.4f} ± {vals.std():.4f}" in table
    # the oracle ran 20 touches: no value at 50, and it is the best at 10
    oracle_row = next(line for line in table.splitlines() if "| oracle |" in line)
    assert oracle_row.endswith("| — |")
    ovals = np.array([curves[("oracle", "../meshes/bunny.obj", s)][10] for s in range(3)])
    assert f"**{ovals.mean():.4f} ± {ovals.std():.4f}**" in oracle_row
    hd = rt.metric_table(loaded, "hausdorff_norm", [0])
    assert f"{10 * np.mean([0.05, 0.06, 0.07]):.4f}" in hd


def test_touches_to_reach_the_reference_error(runs) -> None:
    a, b, curves = runs
    loaded = rt.load_runs([a, b])
    table = rt.reach_table(loaded, "ref", ["fast", "rand", "oracle"])
    row = table.splitlines()[2]
    # direct: first step where the curve is <= the reference's value at step 50
    per_seed = []
    for s in range(3):
        target = curves[("ref", "../meshes/bunny.obj", s)][50]
        hit = np.flatnonzero(curves[("fast", "../meshes/bunny.obj", s)] <= target)[0]
        per_seed.append(str(hit))
    mean_target = np.mean([curves[("ref", "../meshes/bunny.obj", s)][50] for s in range(3)])
    mean_fast = np.mean([curves[("fast", "../meshes/bunny.obj", s)] for s in range(3)], axis=0)
    mean_hit = int(np.flatnonzero(mean_fast <= mean_target)[0])
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[0] == "bunny" and cells[1].startswith(f"{mean_target:.4f}")
    assert cells[2] == str(mean_hit) and cells[3] == ", ".join(per_seed)
    assert mean_hit < 50
    assert cells[4] == "—" and cells[5] == "—, —, —"  # random never gets there
    assert rt._per_seed_text([3, None, 5, 7, None, 9]) == "4/6, median 6"
    assert rt._per_seed_text([None] * 5) == "0/5"
    assert rt.first_reach(np.array([3.0, 2.0, 1.0]), 2.0) == 1
    assert rt.first_reach(np.array([3.0, 2.0]), 1.0) is None


def test_bad_inputs_are_named(tmp_path: Path, runs) -> None:
    a, _, _ = runs
    with pytest.raises(FileNotFoundError, match="no evaluate.py output"):
        rt.load_runs([tmp_path / "nowhere"])
    with pytest.raises(ValueError, match="is in both"):
        rt.load_runs([a, a / "runs.csv"])
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "runs.csv").write_text("x,y\n1,2\n")
    with pytest.raises(ValueError, match="not an evaluate.py runs.csv"):
        rt.load_runs([bad])
    with pytest.raises(ValueError, match="reference policy 'nope'"):
        rt.reach_table(rt.load_runs([a]), "nope")
    assert rt.main([str(bad)]) == 2


def test_cli_writes_the_tables_atomically(tmp_path: Path, runs, capsys) -> None:
    a, b, _ = runs
    out = tmp_path / "tables.md"
    assert (
        rt.main(
            [
                str(a),
                str(b),
                "--steps",
                "0",
                "10",
                "--reference",
                "ref",
                "--label",
                "oracle=oracle (upper bound)",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    text = out.read_text()
    assert text == capsys.readouterr().out
    assert "oracle (upper bound)" in text and "### Touches to reach ref" in text


def _suite_runs(tmp_path: Path) -> Path:
    """Two policies on 6 objects x 4 seeds; 'good' is 'bad' halved, one object far worse."""
    rng = np.random.default_rng(3)
    curves = {}
    for obj in range(6):
        for seed in range(4):
            base = np.linspace(0.06, 0.02, 11) * (1 + 0.3 * rng.random())
            if obj == 5:
                base = base * 4  # the hard object
            curves[("bad", f"suite:{9000 + obj}", seed)] = base
            curves[("good", f"suite:{9000 + obj}", seed)] = base / 2
    return _write_runs(tmp_path / "suite", curves)


def test_iqm_is_the_interquartile_mean_over_objects_and_seeds(tmp_path: Path) -> None:
    pytest.importorskip("rliable")
    runs = rt.load_runs([_suite_runs(tmp_path)])
    arr, objects = rt.score_array(runs, "good", "chamfer_norm")
    assert arr.shape == (4, 6, 11) and objects[0] == "suite:9000"
    point, ci = rt.iqm_intervals({"good": arr[..., [0, 10]]}, reps=300)
    # direct formula: mean of the middle 50% of all 24 episode values (scipy's trim_mean 25%)
    from scipy.stats import trim_mean

    for k, step in enumerate((0, 10)):
        assert point["good"][k] == pytest.approx(trim_mean(arr[..., step].ravel(), 0.25))
        assert ci["good"][0, k] <= point["good"][k] <= ci["good"][1, k]
    again = rt.iqm_intervals({"good": arr[..., [0, 10]]}, reps=300)
    np.testing.assert_array_equal(again[1]["good"], ci["good"])  # seeded bootstrap
    table = rt.iqm_table(runs, "chamfer_norm", [0, 10], ["good", "bad"], "bad", reps=300)
    good_row = next(line for line in table.splitlines() if line.startswith("| good"))
    assert "suite:9005" in good_row  # the worst object is named
    assert "24/24 | 0 |" not in good_row and "24/24" in good_row  # halved error: reached early
    reach = rt.reach_steps(runs, "good", "bad", "chamfer_norm")
    assert reach.shape == (4, 6) and np.all(reach <= 10)


def test_iqm_needs_the_same_seeds_on_every_object(tmp_path: Path) -> None:
    curves = {
        ("p", "a", 0): np.ones(3),
        ("p", "a", 1): np.ones(3),
        ("p", "b", 0): np.ones(3),
    }
    runs = rt.load_runs([_write_runs(tmp_path / "x", curves)])
    with pytest.raises(ValueError, match="same seeds on every object"):
        rt.score_array(runs, "p", "chamfer_norm")


def test_iqm_curves_png(tmp_path: Path) -> None:
    pytest.importorskip("rliable")
    runs = rt.load_runs([_suite_runs(tmp_path)])
    out = tmp_path / "curves.png"
    rt.iqm_curves(runs, out, reps=100)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
