"""Where things live on disk: the one ``domains/X`` -> sibling-folder rule."""

from __future__ import annotations

from pathlib import Path


def sibling(domain_dir: Path | str, folder: str) -> Path | None:
    """``R/domains/<rel>`` -> ``R/<folder>/<rel>``; None outside a ``domains/`` folder.

    ``folder`` is ``htn_specs`` (the CC-HTN specs) or ``build`` (compile artifacts).
    """
    d = Path(domain_dir).resolve()
    parts = d.parts
    if "domains" not in parts:
        return None
    k = len(parts) - 1 - parts[::-1].index("domains")
    return Path(*parts[:k]) / folder / Path(*parts[k + 1:])


def spec_candidates(domain_dir: Path | str) -> list[Path]:
    """The places a domain's specs may be, in the order they are looked for."""
    base = sibling(domain_dir, "htn_specs")
    return [] if base is None else [base, base.with_suffix(".yaml")]
