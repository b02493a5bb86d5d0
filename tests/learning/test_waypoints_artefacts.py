"""Model directories: save / load round trip, and a clear one-line InputError naming the
file for every kind of corrupt or mismatched model."""

from __future__ import annotations

import json
import shutil

import pytest
import torch

from intentguide.errors import InputError
from intentguide.learning.waypoints import NeuralWaypointer
from intentguide.learning.waypoints.artefacts import (
    CARD,
    CONFIG,
    WEIGHTS,
    build_model,
    load_model,
    save_model,
)
from intentguide.learning.waypoints.config import ModelConfig, TrainConfig


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    """A randomly initialised small model, saved."""
    cfg = ModelConfig(train=TrainConfig(hidden=16, layers=2))
    torch.manual_seed(0)
    model = build_model(cfg)
    d = tmp_path_factory.mktemp("models") / "wp"
    save_model(d, model, cfg, {"schema": "intentguide.waypointer-card/1", "note": "test"})
    return d


@pytest.fixture
def copy_dir(model_dir, tmp_path):
    d = tmp_path / "copy"
    shutil.copytree(model_dir, d)
    return d


def _one_line_naming(exc: InputError, path) -> None:
    msg = str(exc)
    assert "\n" not in msg
    assert str(path) in msg, msg


def test_roundtrip_same_weights(model_dir):
    lm = load_model(model_dir)
    again = load_model(model_dir)
    for k, v in lm.model.state_dict().items():
        assert torch.equal(v, again.model.state_dict()[k])
    assert lm.config.train.hidden == 16 and lm.card["note"] == "test"
    assert sorted(p.name for p in model_dir.iterdir()) == sorted([WEIGHTS, CONFIG, CARD])
    assert not any(p.suffix in (".pt", ".pkl", ".bin") for p in model_dir.iterdir())


@pytest.mark.parametrize("name", [WEIGHTS, CONFIG, CARD])
def test_missing_file(copy_dir, name):
    (copy_dir / name).unlink()
    with pytest.raises(InputError, match="is missing") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / name)


def test_not_a_directory(tmp_path):
    with pytest.raises(InputError, match="not a model directory") as ei:
        NeuralWaypointer(tmp_path / "nope")
    _one_line_naming(ei.value, tmp_path / "nope")


@pytest.mark.parametrize("name", [CONFIG, CARD])
def test_bad_json(copy_dir, name):
    (copy_dir / name).write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / name)


def test_config_wrong_schema(copy_dir):
    cfg = json.loads((copy_dir / CONFIG).read_text())
    cfg["schema"] = "something/9"
    (copy_dir / CONFIG).write_text(json.dumps(cfg))
    with pytest.raises(InputError, match="not a waypoint-model config") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / CONFIG)


def test_encoding_version_mismatch(copy_dir):
    cfg = json.loads((copy_dir / CONFIG).read_text())
    cfg["encoding_version"] = "intentguide.waypointer-encoding/0"
    (copy_dir / CONFIG).write_text(json.dumps(cfg))
    with pytest.raises(InputError, match="encoding version") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / CONFIG)


def test_input_dim_mismatch(copy_dir):
    cfg = json.loads((copy_dir / CONFIG).read_text())
    cfg["input_dim"] = 50
    (copy_dir / CONFIG).write_text(json.dumps(cfg))
    with pytest.raises(InputError, match="input_dim") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / CONFIG)


def test_shape_mismatch(copy_dir):
    cfg = json.loads((copy_dir / CONFIG).read_text())
    cfg["train"]["hidden"] = 32
    (copy_dir / CONFIG).write_text(json.dumps(cfg))
    with pytest.raises(InputError, match="shape") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / WEIGHTS)


def test_tensor_names_mismatch(copy_dir):
    cfg = json.loads((copy_dir / CONFIG).read_text())
    cfg["train"]["layers"] = 3
    (copy_dir / CONFIG).write_text(json.dumps(cfg))
    with pytest.raises(InputError, match="do not match") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / WEIGHTS)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "header", "empty"])
def test_corrupt_safetensors(copy_dir, damage):
    p = copy_dir / WEIGHTS
    raw = p.read_bytes()
    if damage == "truncate":
        p.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        p.write_bytes(b"\x00\x01garbage" * 50)
    elif damage == "header":  # a header length pointing past the end of the file
        p.write_bytes((10**9).to_bytes(8, "little") + raw[8:])
    else:
        p.write_bytes(b"")
    with pytest.raises(InputError, match="not a valid safetensors file") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, p)


def test_non_finite_weights(copy_dir):
    lm = load_model(copy_dir)
    with torch.no_grad():
        next(lm.model.parameters())[0, 0] = float("nan")
    save_model(copy_dir, lm.model, lm.config, lm.card)
    with pytest.raises(InputError, match="non-finite") as ei:
        load_model(copy_dir)
    _one_line_naming(ei.value, copy_dir / WEIGHTS)


def test_train_config_validation():
    with pytest.raises(ValueError):
        TrainConfig(variant="sometimes")
    with pytest.raises(ValueError):
        TrainConfig(log_std_min=1.0, log_std_max=0.0)
    with pytest.raises(ValueError):
        TrainConfig(unknown_key=1)
