"""Policy banks: counting, next-step distributions, sampling and enumeration."""

from cdp_symbolic.policies.bank import GoalBank, PolicyBank, StepVocab, build_bank
from cdp_symbolic.policies.sampling import enumerate_sequences, randbelow, sample_sequence

__all__ = [
    "GoalBank",
    "PolicyBank",
    "StepVocab",
    "build_bank",
    "enumerate_sequences",
    "randbelow",
    "sample_sequence",
]
