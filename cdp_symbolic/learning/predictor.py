"""One interface for goal predictors: fit, per-prefix probabilities, save, load.

A predictor approximates the exact belief ``b(g | s_1..s_t)`` (Sec. 4.3.1). Models
are folders: ``model.json`` (kind, domain hash, goals, vocabulary, configuration,
training log) plus, for learned weights, ``weights.pt`` (a torch state dict, loaded
with ``weights_only=True``) or ``weights.npz`` (loaded with ``allow_pickle=False``).
A model refuses a domain whose input files differ from the ones it was trained on.

:func:`load_predictor` is what the planner calls (``cdp eval --belief MODEL``); the
name ``bayes`` stands for the exact predictor and needs no file.
"""

from __future__ import annotations

import importlib
import json
import zipfile
from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from cdp_symbolic.artifacts import dumps, input_hash, write_dir_atomic
from cdp_symbolic.errors import CdpInputError, suggest
from cdp_symbolic.learning.sequences import SequenceSet, encode, last_rows

MODEL_FORMAT = "cdp-goal-predictor/1"
MODEL_FILE = "model.json"

# kind -> "module:class", imported only when used (the transformer needs torch)
PREDICTORS: dict[str, str] = {
    "transformer": "cdp_symbolic.learning.transformer:TransformerPredictor",
    "sklearn": "cdp_symbolic.learning.sklearn_model:SklearnPredictor",
    "ngram": "cdp_symbolic.learning.ngram_model:NGramPredictor",
    "bayes": "cdp_symbolic.learning.bayes_model:BayesPredictor",
}


class Predictor(ABC):
    """Maps step sequences to distributions over the domain's goals (bank order)."""

    kind: ClassVar[str]

    def __init__(
        self,
        goals: tuple[str, ...],
        vocab: tuple[str, ...],
        domain_hash: str,
        config: dict[str, Any] | None = None,
    ) -> None:
        self.goals = tuple(goals)
        self.vocab = tuple(vocab)
        self.domain_hash = domain_hash
        self.config: dict[str, Any] = dict(config or {})
        self.training: dict[str, Any] = {}

    # -- the interface -----------------------------------------------------------
    @abstractmethod
    def fit(self, train: SequenceSet, val: SequenceSet | None = None) -> dict[str, Any]:
        """Train on ``train`` (``val`` for calibration or early stopping); a training log."""

    @abstractmethod
    def prefix_proba(self, seqs: SequenceSet) -> np.ndarray:
        """(seqs.num_prefixes, G): the goal distribution after every prefix of every sequence."""

    def predict_proba(self, sequences: Sequence[Sequence[str]]) -> np.ndarray:
        """(len(sequences), G): the goal distribution after each whole sequence.

        An empty sequence gets the uniform prior; an unknown step is an input error.
        """
        seqs = encode(sequences, self.vocab, self.goals)
        out = np.full((len(seqs), len(self.goals)), 1.0 / len(self.goals))
        nonempty = seqs.lengths > 0
        if nonempty.any():
            probs = self.prefix_proba(seqs)
            out[nonempty] = probs[last_rows(seqs)[nonempty]]
        return out

    # -- persistence -------------------------------------------------------------
    def weights(self) -> dict[str, bytes]:
        """Extra files of the model folder (name -> bytes)."""
        return {}

    def state(self) -> dict[str, Any]:
        """Extra JSON state stored in model.json (small models keep everything here)."""
        return {}

    def save(self, path: Path | str) -> None:
        meta = {
            "format": MODEL_FORMAT,
            "kind": self.kind,
            "domain_hash": self.domain_hash,
            "goals": list(self.goals),
            "vocab": list(self.vocab),
            "config": self.config,
            "training": self.training,
            "state": self.state(),
        }
        write_dir_atomic(Path(path), {MODEL_FILE: dumps(meta), **self.weights()})

    @classmethod
    def from_files(cls, meta: dict[str, Any], folder: Path, bank: Any) -> Predictor:
        """Rebuild from model.json's content and the folder's weight files."""
        raise NotImplementedError

    def check_loaded(self) -> None:
        """Raise ``ValueError`` naming what is wrong with loaded weights (a shape, a
        non-finite value); a model that passes gives a distribution for every prefix.
        The exact predictor has no weights: nothing to check."""
        return None


def merge_config(defaults: dict[str, Any], config: dict[str, Any] | None) -> dict[str, Any]:
    """``defaults`` overridden by the given options that are not None."""
    return {**defaults, **{k: v for k, v in (config or {}).items() if v is not None}}


def predictor_class(kind: str) -> type[Predictor]:
    if kind not in PREDICTORS:
        raise CdpInputError(
            f"unknown predictor {kind!r}", path="--model", hint=suggest(kind, list(PREDICTORS))
        )
    module, name = PREDICTORS[kind].split(":")
    return getattr(importlib.import_module(module), name)


def domain_hash(dom: Any) -> str:
    """The hash a dataset or model carries: the domain's input files (PDDL + specs)."""
    return input_hash(dom.input_files(), {})


def read_model_meta(path: Path | str) -> dict[str, Any]:
    folder = Path(path)
    meta_path = folder / MODEL_FILE
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise CdpInputError(
            "not a model folder (no model.json); train one with `cdp train`", path=folder
        ) from err
    except (OSError, json.JSONDecodeError) as err:
        raise CdpInputError(f"unreadable model: {err}", path=meta_path) from err
    if not isinstance(meta, dict) or meta.get("format") != MODEL_FORMAT:
        raise CdpInputError(f"not a {MODEL_FORMAT} model", path=meta_path)
    return meta


def load_predictor(path: Path | str, dom: Any) -> Predictor:
    """The predictor stored at ``path`` (or ``"bayes"``: exact), checked against ``dom``.

    ``dom`` is a loaded domain (:func:`cdp_symbolic.compiler.pipeline.load`); its goals
    and vocabulary must be the model's, and its input files hash to the model's hash.
    """
    from cdp_symbolic.learning.io import check_domain

    expected = domain_hash(dom)
    if str(path) == "bayes":
        return predictor_class("bayes")(
            dom.bank.names, dom.bank.vocab.steps, expected, bank=dom.bank
        )
    meta = read_model_meta(path)
    meta_path = Path(path) / MODEL_FILE
    _verify_model_files(Path(path))
    check_domain(str(meta.get("domain_hash")), expected, meta_path, "the model")
    if (
        tuple(meta.get("goals", ())) != dom.bank.names
        or tuple(meta.get("vocab", ())) != dom.bank.vocab.steps
    ):
        raise CdpInputError(
            "the model's goals or vocabulary differ from the domain's", path=meta_path
        )
    cls = predictor_class(str(meta.get("kind")))
    try:
        model = cls.from_files(meta, Path(path), dom.bank)
        model.check_loaded()
    except (KeyError, TypeError, ValueError, OSError, EOFError, zipfile.BadZipFile) as err:
        raise CdpInputError(f"broken model files: {err}", path=path) from err
    return model


def _verify_model_files(folder: Path) -> None:
    """model.json and the weights are the bytes ``cdp train`` wrote (the marker's
    sha256); files other commands added (a plot) are not part of the model."""
    from cdp_symbolic.artifacts import read_marker, require_verified

    marker = read_marker(folder) or {}
    added = marker.get("added", {})
    names = [f for f in marker.get("files", [MODEL_FILE]) if f not in added]
    require_verified(folder, names, "train the model again with `cdp train`")
