"""The numpy waypointer backend against the torch one: same mean prediction (float32
tolerance) and the same waypoints on many plans; the `neural` factory uses it; its
loader checks the model directory."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from intentguide.errors import InputError
from intentguide.learning.waypoints.predict import NeuralWaypointer, shipped_model_dir
from intentguide.pipeline import make_reasoner, make_waypointer
from intentguide.scenario.sampling import sample_scenario

pytest.importorskip("torch")


def test_numpy_backend_matches_torch():
    a, b = NeuralWaypointer(backend="torch"), NeuralWaypointer()
    x = np.random.default_rng(0).normal(size=(64, 51))
    for u, v in zip(a.predict_raw(x), b.predict_raw(x), strict=True):
        assert np.abs(u - v).max() < 1e-4
    h = make_reasoner("heuristic", 1)
    for i in range(25):
        sc = sample_scenario(9, i)
        p = h.plan(sc, [])
        for wa, wb in zip(a.waypoints(sc, p).waypoints, b.waypoints(sc, p).waypoints,
                          strict=True):
            assert (wa.behavior, wa.domain, wa.steps) == (wb.behavior, wb.domain, wb.steps)
            assert np.abs(np.subtract(wa.roe_m, wb.roe_m)).max() < 1e-3  # metres


def test_factory_is_numpy():
    assert make_waypointer("neural").backend == "numpy"


def test_numpy_loader_checks(tmp_path):
    d = tmp_path / "m"
    shutil.copytree(shipped_model_dir(), d)
    cfg = json.loads((d / "config.json").read_text())
    cfg["train"]["hidden"] = 128
    (d / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(InputError, match="do not match"):
        NeuralWaypointer(d, backend="numpy")
    (d / "model.safetensors").write_bytes(b"junk")
    with pytest.raises(InputError, match="model.safetensors"):
        NeuralWaypointer(d, backend="numpy")
    with pytest.raises(InputError, match="not a model directory"):
        NeuralWaypointer(tmp_path / "nope", backend="numpy")


def test_numpy_backend_is_the_same_under_other_cpu_kernels():
    """The waypoints must not depend on which BLAS kernel / SIMD exp numpy picks: a child
    process forced onto the Haswell kernels without AVX-512 gives the same bits."""
    import hashlib
    import os
    import subprocess
    import sys

    code = ("import hashlib, numpy as np\n"
            "from intentguide.learning.waypoints.predict import NeuralWaypointer\n"
            "x = np.random.default_rng(4).normal(size=(256, 51))\n"
            "m, s = NeuralWaypointer().predict_raw(x)\n"
            "print(hashlib.sha256(m.tobytes() + s.tobytes()).hexdigest())\n")
    m, s = NeuralWaypointer().predict_raw(np.random.default_rng(4).normal(size=(256, 51)))
    here = hashlib.sha256(m.tobytes() + s.tobytes()).hexdigest()
    env = {**os.environ, "OPENBLAS_CORETYPE": "Haswell",
           "NPY_DISABLE_CPU_FEATURES": "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL "
                                       "AVX512_ICL AVX512_SPR"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == here
