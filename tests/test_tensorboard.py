"""``run --log tensorboard``: each trial's scalars against ``N_p``, written by Ray Tune's TBX logger,
read back from the event files (TFRecord framing, tensorboardX's ``Event`` protobuf)."""

from __future__ import annotations

import json
import struct
from collections import defaultdict
from pathlib import Path

import pytest

from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.run.runner import EXPERIMENT, run_trials

event_pb2 = pytest.importorskip("tensorboardX.proto.event_pb2", reason="tensorboardX comes with ray[tune]")
pytestmark = pytest.mark.slow


def scalars(path: Path) -> dict[str, list[tuple[int, float]]]:
    """tag -> [(step, value)] of one event file: records of (u64 length, u32 crc, data, u32 crc)."""
    found: dict[str, list[tuple[int, float]]] = defaultdict(list)
    data = path.read_bytes()
    at = 0
    while at < len(data):
        (length,) = struct.unpack("<Q", data[at:at + 8])
        event = event_pb2.Event.FromString(data[at + 12:at + 12 + length])
        at += 12 + length + 4
        for value in event.summary.value:
            found[value.tag].append((event.step, value.simple_value))
    return dict(found)


def test_each_trial_logs_score_value_and_u_p_against_n_p(tmp_path):
    trial = TrialConfig(env="star-mdp", strategy="oprl-uncertainty", budget=8, batch_size=4, seed=0)
    result = run_trials([trial], tmp_path / "run", workers=1, progress=False, sealed=False,
                        log_format="tensorboard")
    curve = result.curves
    (events,) = (tmp_path / "run" / EXPERIMENT).glob("*/events.out.tfevents.*")
    logged = scalars(events)
    assert [step for step, _ in logged["ray/tune/score"]] == [0, 4, 8]  # the checkpoints' N_p
    assert [v for _, v in logged["ray/tune/score"]] == pytest.approx(curve["score"].tolist(), rel=1e-6)
    assert [v for _, v in logged["ray/tune/value"]] == pytest.approx(curve["value"].tolist(), rel=1e-6)
    # u_P: the mean over each batch of 4 pairs asked, logged at the checkpoint after it
    assert [step for step, _ in logged["ray/tune/u_P"]] == [4, 8]
    assert all(value >= 0 for _, value in logged["ray/tune/u_P"])
    assert "ray/tune/seed" not in logged and "ray/tune/n_prefs" not in logged  # the step is N_p
    asked = [json.loads(line) for line in next((tmp_path / "run" / "finished").glob("*/queries.jsonl")).open()]
    batches = [[q["reasons"]["u_P"] for q in asked if (n - 4) < q["n_prefs"] <= n] for n in (4, 8)]
    assert [v for _, v in logged["ray/tune/u_P"]] == pytest.approx([sum(b) / len(b) for b in batches], rel=1e-6)
