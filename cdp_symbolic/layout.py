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
    return Path(*parts[:k]) / folder / Path(*parts[k + 1 :])


def spec_candidates(domain_dir: Path | str) -> list[Path]:
    """The places a domain's specs may be, in the order they are looked for."""
    base = sibling(domain_dir, "htn_specs")
    return [] if base is None else [base, base.with_suffix(".yaml")]


def find_specs(domain_dir: Path | str) -> Path:
    """``R/domains/<rel>`` -> ``R/htn_specs/<rel>`` (a folder) or ``R/htn_specs/<rel>.yaml``."""
    from cdp_symbolic.errors import CdpInputError

    cands = spec_candidates(domain_dir)
    if not cands:
        raise CdpInputError(
            "cannot locate the specs: the domain is not inside a domains/ folder",
            path=domain_dir,
            hint="pass --specs PATH",
        )
    for cand in cands:
        if cand.exists():
            return cand
    want = cands[0]
    raise CdpInputError(
        f"no CC-HTN specs for this domain: expected {want}/ or {want}.yaml",
        path=domain_dir,
        hint="or pass --specs PATH",
    )


def map_spec(map_dir: Path | str) -> Path:
    """A hide-and-seek map's strategy file: ``R/htn_specs/<d>/<map>.yaml``."""
    base = sibling(map_dir, "htn_specs")
    if base is None:  # outside domains/: the same shape, two levels up
        folder = Path(map_dir)
        root = folder.parent.parent.parent
        return root / "htn_specs" / folder.parent.name / f"{folder.name}.yaml"
    return base.with_suffix(".yaml")


def build_dir(domain_dir: Path | str) -> Path:
    """Compile artifacts: ``R/domains/<rel>`` -> ``R/build/<rel>``; elsewhere a ``build/``
    folder beside the domain (never inside it: a command does not write into its input)."""
    out = sibling(domain_dir, "build")
    if out is not None:
        return out
    d = Path(domain_dir).resolve()
    return d.parent / "build" / d.name
