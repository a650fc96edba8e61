"""A live study file: who plays which method on which goal, consent, questionnaire.

.. code-block:: yaml

    name: kitchen-pilot
    methods: [cdp, recursive-bayes, passive]   # counterbalanced by a Latin square
    goals: [Plain Parfait, Fruit Oatmeal, Pasta Salad]
    goals_per_participant: 2                    # default: every goal
    seed: 0
    consent: |
      You will cook with a robot ...
    questionnaire:
      scale: 7                                  # Likert 1..scale (default 5)
      items:
        - {id: understood, text: "The robot understood what I was making."}
    show_internals: false                       # the belief and M(s,H) on the page

Participant ``p`` (0-based, in order of first arrival) plays methods in row ``p`` of a
balanced Latin square (:func:`latin_row`) and goals ``goals[(p*k + j) % len(goals)]``,
``j < k = goals_per_participant``; its episodes are every goal under the first method,
then under the second, and so on. Every episode has seed ``seed`` and trial ``p``, so
two participants' episodes of one (goal, method) differ, and one participant's
episodes of a goal under different methods face the same draws.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cdp_symbolic.errors import CdpInputError

MAX_STUDY_BYTES = 256 * 1024
MAX_ITEMS = 50
MAX_SCALE = 11


@dataclass(frozen=True, slots=True)
class Item:
    """One Likert item: an identifier and the statement shown."""

    id: str
    text: str


@dataclass(frozen=True, slots=True)
class Study:
    name: str
    methods: tuple[str, ...]
    goals: tuple[str, ...]
    goals_per_participant: int
    seed: int
    consent: str
    scale: int
    items: tuple[Item, ...]
    show_internals: bool = False

    def episodes(self, participant: int) -> list[tuple[str, str | None]]:
        """Participant ``participant``'s (method, goal) episodes, in play order."""
        k, n = self.goals_per_participant, len(self.goals)
        if n == 0:  # a domain whose person has no goal to assign (hide-and-seek)
            return [(m, None) for m in latin_row(self.methods, participant)]
        goals = [self.goals[(participant * k + j) % n] for j in range(k)]
        return [(m, g) for m in latin_row(self.methods, participant) for g in goals]

    def public(self) -> dict:
        """What the page may show a participant (no assignment of anyone)."""
        return {
            "name": self.name,
            "consent": self.consent,
            "scale": self.scale,
            "items": [{"id": i.id, "text": i.text} for i in self.items],
            "show_internals": self.show_internals,
        }


def latin_row(items: tuple[str, ...] | list[str], participant: int) -> list[str]:
    """Row ``participant`` of a balanced Latin square (Williams design) over ``items``:
    every item in every position equally often over n rows (n even) or 2n rows (n odd),
    and every ordered pair adjacent equally often."""
    n = len(items)
    row, j, h = [], 0, 0
    for i in range(n):
        if i < 2 or i % 2 != 0:
            val, j = j, j + 1
        else:
            val, h = n - h - 1, h + 1
        row.append(items[(val + participant) % n])
    if n % 2 != 0 and participant % 2 != 0:
        row.reverse()
    return row


def load_study(path: Path | str, methods: list[str], goals: list[str]) -> Study:
    """Read and check a study file against the domain's ``goals`` and the ``methods``."""
    from cdp_symbolic.errors import suggest
    from cdp_symbolic.htn.yamlread import Ctx, compose

    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as err:
        raise CdpInputError(f"cannot read the study file: {err.strerror}", path=path) from err
    if size > MAX_STUDY_BYTES:
        raise CdpInputError(f"expected at most {MAX_STUDY_BYTES} bytes, found {size}", path=path)
    root = compose(path.read_text(encoding="utf-8"), path)
    ctx = Ctx(path)
    if root is None:
        raise CdpInputError("expected a study (a mapping), found an empty file", path=path)
    top = ctx.mapping(root, "the study")
    known = {
        "name",
        "methods",
        "goals",
        "goals_per_participant",
        "seed",
        "consent",
        "questionnaire",
        "show_internals",
    }
    for key, (k, _) in top.items():
        if key not in known:
            raise ctx.err(k, f"unknown key {key!r}", hint=suggest(key, known))
    for key in ("methods", "goals", "consent") if goals else ("methods", "consent"):
        if key not in top:
            raise ctx.err(root, f"the study needs {key!r}")
    if not goals and "goals" in top:
        raise ctx.err(top["goals"][0], "this domain assigns no goals (the person plays freely)")

    def names(key: str, allowed: list[str]) -> tuple[str, ...]:
        node = top[key][1]
        out = []
        for n in ctx.seq(node, key):
            name = ctx.scalar(n, f"a name in {key}")
            if name not in allowed:
                raise ctx.err(n, f"unknown {key[:-1]} {name!r}", hint=suggest(name, allowed))
            if name in out:
                raise ctx.err(n, f"{name!r} is listed twice in {key}")
            out.append(name)
        if not out:
            raise ctx.err(node, f"expected at least one name in {key}, found none")
        return tuple(out)

    ms = names("methods", methods)
    gs = names("goals", goals) if goals else ()

    def integer(key: str, default: int, lo: int, hi: int) -> int:
        if key not in top:
            return default
        node = top[key][1]
        if not ctx.is_int(node) or not lo <= ctx.integer(node) <= hi:
            raise ctx.err(node, f"{key}: expected an integer in [{lo}, {hi}]")
        return ctx.integer(node)

    k = integer("goals_per_participant", len(gs), 1, len(gs)) if gs else 0
    seed = integer("seed", 0, 0, 2**63 - 1)
    consent = ctx.scalar(top["consent"][1], "the consent text (a string)")
    scale, items = 5, []
    if "questionnaire" in top:
        q = ctx.mapping(top["questionnaire"][1], "questionnaire")
        if "scale" in q:
            node = q["scale"][1]
            if not ctx.is_int(node) or not 2 <= ctx.integer(node) <= MAX_SCALE:
                raise ctx.err(node, f"scale: expected an integer in [2, {MAX_SCALE}]")
            scale = ctx.integer(node)
        nodes = ctx.seq(q["items"][1], "items") if "items" in q else []
        if len(nodes) > MAX_ITEMS:
            raise ctx.err(q["items"][1], f"expected at most {MAX_ITEMS} items")
        for node in nodes:
            m = ctx.mapping(node, "an item")
            if "id" not in m or "text" not in m:
                raise ctx.err(node, "an item needs an id and a text")
            ident = ctx.scalar(m["id"][1], "an item id")
            if not ident.replace("_", "").replace("-", "").isalnum() or len(ident) > 64:
                raise ctx.err(
                    m["id"][1], f"expected an id of letters, digits, _ or -, found {ident!r}"
                )
            if any(i.id == ident for i in items):
                raise ctx.err(m["id"][1], f"item id {ident!r} is used twice")
            items.append(Item(ident, ctx.scalar(m["text"][1], "an item text")))
    show = (
        ctx.boolean(top["show_internals"][1], "show_internals")
        if "show_internals" in top
        else False
    )
    name = ctx.scalar(top["name"][1], "a name") if "name" in top else path.stem
    return Study(name, ms, gs, k, seed, consent, scale, tuple(items), show)
