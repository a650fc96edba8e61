"""The CC-HTN YAML loader: variants, edits, and located errors."""

from __future__ import annotations

import pytest

from cdp_symbolic.errors import CdpInputError
from cdp_symbolic.htn import NodeKind, load_specs

BASE = """
goals:
  - name: Base
    abstract: true
    condition: "(and (a) (b))"
    htn:
      id: root
      chain:
        - id: prep
          clique: ["(s1)", "(s2)"]
        - "(s3)"
  - name: Plus
    extends: Base
    insert:
      - {into: prep, at: start, nodes: ["(s0)"]}
      - {into: root, at: 1, nodes: [{clique: ["(t1)", "(t2)"], interleave: false, id: tops}]}
    add_condition: "(and (b) (c))"
  - name: Minus
    extends: Plus
    remove: ["(s2)", "(t1)", "(t2)"]
  - name: Same
    extends: Base
"""


def test_variants_compose(tmp_path) -> None:
    f = tmp_path / "g.yaml"
    f.write_text(BASE)
    goals = load_specs(f)
    assert goals.names() == ("Plus", "Minus", "Same")  # abstract bases are not goals
    plus = goals.get("Plus")
    assert plus.steps == ("(s0)", "(s1)", "(s2)", "(t1)", "(t2)", "(s3)")
    assert plus.condition == ((True, "(a)"), (True, "(b)"), (True, "(c)"))
    tops = next(n for n in plus.htn.walk() if n.id == "tops")
    assert tops.kind is NodeKind.CLIQUE and not tops.interleave
    assert goals.get("Minus").steps == ("(s0)", "(s1)", "(s3)")  # the emptied clique is gone
    assert goals.get("Same").steps == ("(s1)", "(s2)", "(s3)")
    assert plus.where.line == 12 and str(plus.where.path) == str(f)


@pytest.mark.parametrize(("text", "line", "needle"), [
    ("goals:\n  - name: A\n    extends: B\n  - name: B\n    extends: A\n", 5, "cyclic extends"),
    ("goals:\n  - name: A\n    htn: {chain: ['(x)']}\n    remove: ['(x)']\n", 4,
     "only valid together with extends"),
    ("goals:\n  - name: A\n    htn: {chian: ['(x)']}\n", 3, "did you mean chain"),
    ("goals:\n  - name: A\n    htn: {chain: ['(x)']}\n  - name: B\n    extends: A\n"
     "    insert: [{into: nowhere, nodes: ['(y)']}]\n", 6, "no node with id 'nowhere'"),
    ("goals:\n  - name: A\n    htn: {chain: ['(x']}\n", 3, "expected ')'"),
    ("gaols: []\n", 1, "expected a top-level 'goals' list"),
])
def test_errors_have_file_and_line(tmp_path, text, line, needle) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(CdpInputError) as info:
        load_specs(f)
    err = info.value
    assert err.path == f and err.line == line, str(err)
    assert needle in str(err)
