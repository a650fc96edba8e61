"""Input errors keep their location through pickling (joblib workers) and render once."""

from __future__ import annotations

import pickle

from cdp_symbolic.errors import CdpInputError, UnsupportedError


def test_errors_survive_pickling() -> None:
    err = UnsupportedError(
        "conditional effect", path="d.pddl", line=3, col=4, hint="drop it", trail=("action pour",)
    )
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is UnsupportedError
    assert (back.path, back.line, back.col, back.hint) == ("d.pddl", 3, 4, "drop it")
    assert str(back) == str(err) == "d.pddl:3:4: error: action pour: conditional effect (drop it)"


def test_error_without_location() -> None:
    assert str(CdpInputError("bad")) == "<input>: error: bad"
