"""A run folder's CSV logs read back (policies/curves.py): a resumed run's redone rows, a
column a learner does not log, an empty field, and the learning-curve PNG drawn from them."""

import numpy as np

from uavbridge.policies.curves import plot_curves, read_eval_csv, read_run_csv


def _write(path, header, rows):
    path.write_text("\n".join([",".join(header), *(",".join(map(str, r)) for r in rows)]) + "\n")


def test_read_run_csv_resume_missing_and_empty(tmp_path):
    # rows after 2000 were redone from resume.pt at 1500: the 2000 and 3000 rows give way
    _write(tmp_path / "eval.csv", ["env_steps", "wall_s", "success_rate", "avg_step_cost"],
           [(1000, 60, 0.0, ""), (2000, 120, 0.5, 80), (3000, 180, 0.6, 70),
            (1500, 90, 0.2, "None"), (2500, 150, 0.7, 60)])
    ev = read_eval_csv(tmp_path)
    assert ev["env_steps"].tolist() == [1000, 1500, 2500]
    assert ev["success_rate"].tolist() == [0.0, 0.2, 0.7]
    strict = read_run_csv(tmp_path, "eval.csv", ("avg_step_cost",))
    assert strict["env_steps"].tolist() == [2000, 2500]  # strict: rows without it are skipped
    lenient = read_run_csv(tmp_path, "eval.csv", ("avg_step_cost", "beta1"), strict=False)
    assert np.isnan(lenient["avg_step_cost"][:2]).all() and lenient["avg_step_cost"][2] == 60
    assert np.isnan(lenient["beta1"]).all()
    assert read_run_csv(tmp_path, "progress.csv", ("return",))["env_steps"].size == 0


def test_plot_curves_without_beta(tmp_path):
    _write(tmp_path / "progress.csv", ["env_steps", "success_rate"], [(1000, 0.1), (2000, 0.3)])
    _write(tmp_path / "eval.csv", ["env_steps", "success_rate", "avg_step_cost"],
           [(1000, 0.0, ""), (2000, 0.4, 90)])
    assert plot_curves(tmp_path).read_bytes()[:4] == b"\x89PNG"
    (tmp_path / "eval.csv").unlink()  # a run stopped before its first evaluation
    assert plot_curves(tmp_path).read_bytes()[:4] == b"\x89PNG"
