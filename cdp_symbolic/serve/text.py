"""What a person says, mapped to a legal step: rapidfuzz over step names and aliases.

A domain folder may hold ``aliases.yaml`` (docs/live.md, "Aliases"):

.. code-block:: yaml

    actions:                       # a schema's other words
      gather: [get, grab, take]
    objects:                       # an object's other words
      chocolate_chips: [chocolate, choc chips]
    steps:                         # whole phrases for one ground step
      "(serve pan)": [serve the oatmeal, dish up]
    labels:                        # what the page calls a place (a unary predicate)
      in-storage: Shelf

Every legal step is spelled as phrases: its own words (``gather chocolate chips``),
each action alias with each spelling of its arguments, and its whole-step phrases.
The text loses its filler words (``I'll``, ``the``, ...) and is scored against every
phrase with ``fuzz.token_sort_ratio`` (0-100); a step's score is its best phrase's.
The top step is taken only when its score is at least :data:`THRESHOLD` and leads the
runner-up by :data:`MARGIN`; otherwise nothing is taken and the top 3 are offered.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from cdp_symbolic.errors import CdpInputError

ALIASES_FILE = "aliases.yaml"
THRESHOLD = 80.0
"""The least score (0-100) at which a text is taken as a step without asking."""
MARGIN = 8.0
"""How far the top step must lead the runner-up to be taken without asking."""
MAX_TEXT = 500
"""Characters of text matched (a longer text is refused)."""
MAX_ALIASES = 64
"""Spellings per action, object or step in an aliases file."""
MAX_PHRASES = 64
"""Phrases one step is spelled as (alias combinations beyond this are dropped)."""
MAX_ALIASES_BYTES = 256 * 1024

FILLER = frozenset(
    "i i'll ill i'm im i've ive i'd id we we'll well let's lets me my you your "
    "will shall am is are going gonna to now then next just please ok okay so "
    "the a an some of and also first it that this".split()
)


@dataclass(frozen=True, slots=True)
class Aliases:
    """Other words for action schemas, objects and whole steps (all lower case)."""

    actions: dict[str, tuple[str, ...]] = field(default_factory=dict)
    objects: dict[str, tuple[str, ...]] = field(default_factory=dict)
    steps: dict[str, tuple[str, ...]] = field(default_factory=dict)
    labels: dict[str, str] = field(default_factory=dict)  # predicate -> place name


@dataclass(frozen=True, slots=True)
class Match:
    """``step`` is the step taken (None: ask); ``candidates`` the top 3 (step, score)."""

    step: str | None
    candidates: tuple[tuple[str, float], ...]


def words(text: str) -> list[str]:
    """Lower-case words of ``text``: letters, digits, apostrophes; ``_``/``-`` split."""
    return re.findall(r"[a-z0-9']+", text.lower().replace("_", " ").replace("-", " "))


def clean(text: str) -> str:
    """The text without filler words (all of them filler: the text itself)."""
    ws = words(text)
    kept = [w for w in ws if w not in FILLER]
    return " ".join(kept or ws)


def _split_step(step: str) -> tuple[str, tuple[str, ...]]:
    parts = step.strip().strip("()").split()
    return (parts[0], tuple(parts[1:])) if parts else ("", ())


def phrases(step: str, aliases: Aliases) -> list[str]:
    """Every spelling of ``step`` (its own words first), at most :data:`MAX_PHRASES`."""
    schema, args = _split_step(step)
    heads = [schema, *aliases.actions.get(schema, ())]
    spelt = [[a, *aliases.objects.get(a, ())] for a in args]
    out = [clean(" ".join([schema, *args]))]
    for combo in itertools.product(heads, *spelt):
        if len(out) >= MAX_PHRASES:
            break
        out.append(clean(" ".join(combo)))
    out += [clean(p) for p in aliases.steps.get(step, ())]
    return list(dict.fromkeys(out))[:MAX_PHRASES]


def match(text: str, legal: Sequence[str], aliases: Aliases | None = None) -> Match:
    """Map ``text`` to one of ``legal`` (see the module docstring); never guesses."""
    from rapidfuzz import fuzz

    if len(text) > MAX_TEXT:
        raise CdpInputError(f"expected at most {MAX_TEXT} characters of text, found {len(text)}")
    said = clean(text)
    aliases = aliases or Aliases()
    scored = []
    for step in legal:
        best = max((fuzz.token_sort_ratio(said, p) for p in phrases(step, aliases)), default=0.0)
        scored.append((step, round(float(best), 1)))
    scored.sort(key=lambda sv: (-sv[1], sv[0]))
    top = tuple(scored[:3])
    if not top or not said:
        return Match(None, top)
    lead = top[0][1] - (top[1][1] if len(top) > 1 else 0.0)
    ok = top[0][1] >= THRESHOLD and lead >= MARGIN
    return Match(top[0][0] if ok else None, top)


def load_aliases(domain_dir: Path | str) -> Aliases:
    """``DOMAIN_DIR/aliases.yaml`` if there is one (else no aliases); located errors."""
    from cdp_symbolic.htn.yamlread import Ctx, compose

    path = Path(domain_dir) / ALIASES_FILE
    if not path.is_file():
        return Aliases()
    if path.stat().st_size > MAX_ALIASES_BYTES:
        raise CdpInputError(f"expected at most {MAX_ALIASES_BYTES} bytes", path=path)
    root = compose(path.read_text(encoding="utf-8"), path)
    if root is None:
        return Aliases()
    ctx = Ctx(path)
    top = ctx.mapping(root, "the aliases file")
    unknown = set(top) - {"actions", "objects", "steps", "labels"}
    if unknown:
        key = sorted(unknown)[0]
        raise ctx.err(
            top[key][0], f"unknown key {key!r}; expected actions, objects, steps or labels"
        )
    labels = {}
    if "labels" in top:
        for name, (_, v) in ctx.mapping(top["labels"][1], "labels").items():
            labels[name] = ctx.scalar(v, f"the label of {name} (a string)")
    out: dict[str, dict[str, tuple[str, ...]]] = {}
    for section in ("actions", "objects", "steps"):
        table: dict[str, tuple[str, ...]] = {}
        if section in top:
            for name, (_, v) in ctx.mapping(top[section][1], section).items():
                items = ctx.seq(v, f"{section} {name}")
                if len(items) > MAX_ALIASES:
                    raise ctx.err(v, f"expected at most {MAX_ALIASES} aliases, found {len(items)}")
                spelt = tuple(ctx.scalar(n, "an alias (a string)").lower() for n in items)
                key = " ".join(name.split()) if section == "steps" else name.lower()
                table[key] = spelt
        out[section] = table
    return Aliases(out["actions"], out["objects"], out["steps"], labels)
