"""The lean runtime (torch and numpy backends) of the shipped reasoner against
transformers: same tokenizer output,
same chat prompt, same logits (full and with a KV cache), same decoded answers; its
loader checks the model directory like `load_reasoner`."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from intentguide.errors import InputError
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import default_scenario
from intentguide.vocab import METRICS

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

LOGIT_TOL = 1e-4
LOGIT_REL_TOL = 2e-5
"""float32 forwards in another operation order agree to a few 1e-6 of the logit scale; a
threaded BLAS under load reorders its sums (measured: 0 to 7e-6 at |logit| 17 on an idle
machine, one failure at 1e-4 absolute in a loaded fresh-clone run), so the bound scales
with the largest logit; bf16 or a wrong kernel would be off by about 1e-2 of it."""


def _tol(ref: np.ndarray) -> float:
    return max(LOGIT_TOL, LOGIT_REL_TOL * float(np.abs(ref).max()))


@pytest.fixture(scope="module", params=["torch", "numpy"])
def both(request):
    """(lean model on one backend, transformers' model)."""
    from intentguide.learning.reasoning.lean import load_lean_reasoner
    from intentguide.learning.reasoning.model import load_reasoner

    return load_lean_reasoner(backend=request.param), _reference(load_reasoner)


_REF: list = []


def _reference(load):
    if not _REF:
        _REF.append(load())
    return _REF[0]


def _np(x):
    return x if isinstance(x, np.ndarray) else x.detach().numpy()


def _prompts(dec):
    intents = [list(METRICS), ["safety_margin", "observation", "fuel", "time"]]
    scs = [default_scenario()] + [sample_scenario(5, i) for i in range(3)]
    return [(sc, it, dec.prompt_text(sc, it)) for sc in scs for it in intents]


def test_tokenizer_and_template_match(both):
    from intentguide.learning.reasoning.decode import Decoder

    lean, ref = both
    dl, dr = Decoder(lean.model, lean.tokenizer), Decoder(ref.model, ref.tokenizer)
    assert len(lean.tokenizer) == len(ref.tokenizer)
    assert lean.tokenizer.all_special_ids == sorted(ref.tokenizer.all_special_ids)
    assert lean.tokenizer.pad_token_id == ref.tokenizer.pad_token_id
    assert dl.table.texts == dr.table.texts
    # the lean models score with tree attention, a transformers model with a padded batch
    assert dl.tree_attention and not dr.tree_attention
    assert dl.numpy == (lean.model.backend == "numpy") and not dr.numpy
    for (_, _, p), (_, _, q) in zip(_prompts(dl), _prompts(dr), strict=True):
        assert p == q
        assert lean.tokenizer.encode(p) == ref.tokenizer.encode(q, add_special_tokens=False)


def test_logits_match_transformers(both):
    from intentguide.learning.reasoning.decode import Decoder

    lean, ref = both
    dec = Decoder(lean.model, lean.tokenizer)
    for _, _, p in _prompts(dec)[:2]:
        ids = torch.tensor([lean.tokenizer.encode(p)])
        x = ids.numpy() if getattr(lean.model, "backend", "") == "numpy" else ids
        with torch.inference_mode():
            a = ref.model(input_ids=ids).logits.numpy()
            b = _np(lean.model(input_ids=x).logits)
            assert np.abs(a - b).max() < _tol(a)
            # incremental: a cached prefix, then the rest
            cut = ids.shape[1] - 5
            out = lean.model(input_ids=x[:, :cut], use_cache=True)
            inc = lean.model(input_ids=x[:, cut:], past_key_values=out.past_key_values)
            assert np.abs(_np(inc.logits) - a[:, cut:]).max() < _tol(a)


@pytest.mark.slow
def test_decoded_answers_match_transformers(both):
    from intentguide.learning.reasoning.decode import Decoder

    lean, ref = both
    dl, dr = Decoder(lean.model, lean.tokenizer), Decoder(ref.model, ref.tokenizer)
    for sc, it, _ in _prompts(dl)[:4]:
        assert dl.decode(sc, it).text == dr.decode(sc, it).text


def test_neural_reasoner_picks_the_lean_runtime_for_the_shipped_model():
    from intentguide.learning.reasoning.reasoner import NeuralReasoner

    assert NeuralReasoner().runtime == "numpy"
    assert NeuralReasoner(runtime="lean").runtime == "lean"
    with pytest.raises(InputError, match="runtime"):
        NeuralReasoner(runtime="onnx")


@pytest.mark.parametrize("backend", ["torch", "numpy"])
def test_lean_loader_checks(tmp_path, backend):
    from intentguide.learning.reasoning.lean import load_lean_reasoner
    from intentguide.learning.reasoning.model import shipped_model_dir

    with pytest.raises(InputError, match="not a directory"):
        load_lean_reasoner(tmp_path / "nope", backend)
    d = tmp_path / "m"
    shutil.copytree(shipped_model_dir(), d)
    w = d / "model.safetensors"
    data = bytearray(w.read_bytes())
    data[-1] ^= 0xFF
    w.write_bytes(bytes(data))
    with pytest.raises(InputError, match="sha256"):
        load_lean_reasoner(d, backend)
