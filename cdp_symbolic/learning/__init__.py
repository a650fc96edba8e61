"""Goal predictors that approximate the exact belief (Sec. 4.3.1), and their data.

    dataset.py   ``cdp dataset``: uniform sequences + exact per-prefix posteriors
    joint.py     ``cdp dataset --joint``: human-only steps of simulated joint episodes
    posterior.py vectorised exact Bayes posteriors for batches of sequences
    predictor.py the common interface, the registry, :func:`load_predictor`
    transformer.py / sklearn_model.py / ngram_model.py / bayes_model.py  the four kinds
    metrics.py   accuracy (tie-aware), NLL, ECE, KL to the exact belief

Importing this package does not import torch (only the transformer module does).
"""

from cdp_symbolic.learning.dataset import Format, build_dataset
from cdp_symbolic.learning.io import read_card, read_split
from cdp_symbolic.learning.metrics import evaluate
from cdp_symbolic.learning.posterior import PosteriorEngine
from cdp_symbolic.learning.predictor import (
    PREDICTORS,
    Predictor,
    domain_hash,
    load_predictor,
    predictor_class,
)
from cdp_symbolic.learning.sequences import SequenceSet, encode

__all__ = [
    "PREDICTORS",
    "Format",
    "PosteriorEngine",
    "Predictor",
    "SequenceSet",
    "build_dataset",
    "domain_hash",
    "encode",
    "evaluate",
    "load_predictor",
    "predictor_class",
    "read_card",
    "read_split",
]
