"""`pyroswarm dataset`, `train` and `evaluate` end to end, and their bad-input errors."""

from __future__ import annotations

import json

import numpy as np

from pyroswarm.cli import main
from pyroswarm.fire import io


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_dataset_train_evaluate(tmp_path, capsys, reference):
    data = tmp_path / "d.npz"
    code, out, err = run(
        capsys,
        "dataset",
        "--environments",
        3,
        "--fires",
        2,
        "--quench-variants",
        1,
        "--workers",
        1,
        "--seed",
        1,
        "--out",
        data,
    )
    assert code == 0, err
    assert data.exists() and "3 environments" in out
    model = tmp_path / "m.pt"
    code, out, err = run(
        capsys,
        "train",
        "--model",
        "sq",
        "--data",
        data,
        "--epochs",
        1,
        "--hidden-u",
        8,
        "--hidden-z",
        4,
        "--seed",
        0,
        "--json",
        "--out",
        model,
    )
    assert code == 0, err
    scores = json.loads(out.strip().splitlines()[-1])
    assert set(scores) >= {"all", "frontier", "persistence"} and "iou" in scores["frontier"]
    code, out, err = run(capsys, "evaluate", "--model", model, "--data", data, "--json")
    assert code == 0, err
    line = json.loads(out)
    for part in (line["all"], line["frontier"], line["persistence"]["all"], line["persistence"]["frontier"]):
        assert set(part) >= {"sensitivity", "specificity", "precision", "accuracy"}
        assert all(0.0 <= v <= 1.0 for v in part.values())
    # Cell2Fire-style grids: the reference runs written as ForestGrid files
    ref = reference["Sub20x20"]
    for k in range(3):
        io.write_grids(tmp_path / "g" / "Grids" / f"Grids{k + 1}", ref["grids"][k].astype(bool))
    runs = tmp_path / "runs.csv"
    runs.write_text(
        "ignition,weather\n" + "".join(f"{ref['ignition_cell'][k]},{ref['weather_file'][k]}\n" for k in range(3))
    )
    code, out, err = run(
        capsys,
        "evaluate",
        "--model",
        model,
        "--instance",
        "Sub20x20",
        "--runs",
        runs,
        "--grids",
        tmp_path / "g",
        "--json",
    )
    assert code == 0, err
    # persistence over all cells is what the reference README says it is for these grids (0.972 on all 20)
    assert 0.9 < json.loads(out)["persistence"]["all"]["accuracy"] < 1.0
    code, out, err = run(capsys, "evaluate", "--model", model, "--data", data)
    assert code == 0 and "persistence" in out


def _one_line_error(capsys, *args):
    code, _, err = run(capsys, *args)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_predict_bad_input(tmp_path, capsys):
    err = _one_line_error(capsys, "evaluate", "--model", tmp_path / "none.pt", "--data", tmp_path / "x.npz")
    assert "none.pt not found" in err
    (tmp_path / "junk.npz").write_bytes(b"junk")
    err = _one_line_error(capsys, "train", "--model", "s", "--data", tmp_path / "junk.npz", "--out", tmp_path / "m.pt")
    assert "junk.npz: not a pyroswarm dataset" in err and not (tmp_path / "m.pt").exists()
    err = _one_line_error(capsys, "dataset", "--environments", 0, "--out", tmp_path / "d.npz")
    assert "--environments must be in 1.." in err and not (tmp_path / "d.npz").exists()
    np.savez(tmp_path / "other.npz", meta=np.array(json.dumps({"format": "something"})))
    err = _one_line_error(capsys, "train", "--model", "s", "--data", tmp_path / "other.npz", "--out", tmp_path / "m.pt")
    assert "not a pyroswarm dataset" in err


def test_train_writes_model_and_surrogate_as_a_pair_or_not_at_all(tmp_path, capsys, monkeypatch):
    data = tmp_path / "d.npz"
    code, _, err = run(
        capsys,
        "dataset",
        "--environments",
        2,
        "--fires",
        1,
        "--quench-variants",
        1,
        "--workers",
        1,
        "--seed",
        2,
        "--out",
        data,
    )
    assert code == 0, err
    model = tmp_path / "m.pt"
    args = ("train", "--model", "sq", "--data", data, "--epochs", 1, "--hidden-u", 4, "--hidden-z", 2, "--out", model)
    code, _, err = run(capsys, *args)
    assert code == 0, err
    pair = {p.name: p.read_bytes() for p in (model, tmp_path / "m.surrogate.npz")}
    from pyroswarm.predict.export import ConvexSurrogate

    def disk_full(self, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ConvexSurrogate, "save", disk_full)
    # another seed (other weights), and the surrogate fails to write: the old pair stays, no temp file
    code, _, err = run(capsys, *args[:-2], "--seed", 7, "--out", model)
    assert code == 2 and "cannot write the model (No space left on device)" in err
    assert {p.name: p.read_bytes() for p in (model, tmp_path / "m.surrogate.npz")} == pair
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.npz", "m.pt", "m.surrogate.npz"]
