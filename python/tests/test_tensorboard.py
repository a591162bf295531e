"""The event files every training phase writes beside metrics.csv, read by TensorBoard itself."""

import csv
import signal
import subprocess
import time

import numpy as np
import pytest

from conftest import gsl_binary

event_accumulator = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")

# metrics.csv column -> TensorBoard tag (the names SB3 logs under).
TAGS = {
    "update": "train/n_updates",
    "episodes": "rollout/episodes",
    "mean_return": "rollout/ep_rew_mean",
    "success_rate": "rollout/success_rate",
    "pg_loss": "train/policy_gradient_loss",
    "v_loss": "train/value_loss",
    "entropy": "train/entropy",
    "approx_kl": "train/approx_kl",
    "clip_frac": "train/clip_fraction",
    "explained_variance": "train/explained_variance",
    "learning_rate": "train/learning_rate",
    "samples_per_second": "time/fps",
}


def read(run):
    acc = event_accumulator.EventAccumulator(str(run / "tb"), size_guidance={"scalars": 0})
    acc.Reload()
    return acc


def check_against_csv(run):
    rows = list(csv.DictReader(open(run / "metrics.csv")))
    acc = read(run)
    assert len(list((run / "tb").glob("events.out.tfevents.*"))) == 1
    for column, tag in TAGS.items():
        want = [(int(r["steps"]), float(r[column])) for r in rows if r[column] != ""]
        if not want:
            assert tag not in acc.Tags()["scalars"]
            continue
        got = [(e.step, e.value) for e in acc.Scalars(tag)]
        steps = [s for s, _ in got]
        assert steps == sorted(set(steps)), f"{tag}: steps not strictly increasing: {steps}"
        assert steps == [s for s, _ in want]
        assert np.allclose([v for _, v in got], np.float32([v for _, v in want]), rtol=1e-6, atol=0)
    return rows


def test_every_metrics_column_is_in_tensorboard(tmp_path):
    run = tmp_path / "run"
    subprocess.run([gsl_binary(), "train", "--env", "pendulum", "--steps", "12000", "--out", str(run), "--quiet"], check=True)
    assert len(check_against_csv(run)) == 3


def test_killed_and_resumed_training_has_no_duplicate_steps(tmp_path):
    run = tmp_path / "run"
    cmd = [gsl_binary(), "train", "--env", "pendulum", "--steps", "40000", "--out", str(run), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            if sum(1 for _ in open(run / "metrics.csv")) >= 4:  # header + 3 updates
                break
        except FileNotFoundError:
            pass
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    subprocess.run(cmd + ["--resume"], check=True)
    rows = check_against_csv(run)
    assert [int(r["steps"]) for r in rows] == list(range(4000, 40001, 4000))
