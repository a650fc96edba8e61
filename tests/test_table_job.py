"""The compile's CDP-table worker process gives the in-process bytes, and fails cleanly."""

from __future__ import annotations

import pytest

from cdp_symbolic.compiler.table_job import TableJob, TableSpec, table_parts
from cdp_symbolic.errors import CdpError, CdpInputError


def _spec(**kw: object) -> TableSpec:
    base: dict[str, object] = dict(
        divergence="tv", theta=None, limit=150_000, seed=0, samples=200, top=10
    )
    return TableSpec(**{**base, **kw})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "name, spec",
    [
        ("kitchen", _spec()),  # the vectorised path
        ("furniture", _spec()),  # choices: the one-state path
        ("furniture", _spec(divergence="js", theta=0.5, limit=10, samples=7, seed=3)),  # sampled
    ],
)
def test_worker_gives_the_in_process_bytes(request, name, spec) -> None:
    dom = request.getfixturevalue(name)
    seen: list[tuple[int, int]] = []
    job = TableJob(lambda k, n: seen.append((k, n)))
    job.submit(dom.bank, spec)
    got = job.result()
    job.cancel()
    ref = table_parts(dom.bank, spec)
    assert got.json_text == ref.json_text
    assert got.summary == ref.summary
    assert seen and seen[-1][0] == seen[-1][1]  # progress reached the end


def test_worker_errors_come_back_as_errors(furniture) -> None:
    job = TableJob()
    job.submit(furniture.bank, _spec(divergence="no-such-divergence"))
    with pytest.raises(CdpError, match="CDP-table worker failed") as err:
        job.result()
    assert not isinstance(err.value, CdpInputError)
    assert "no-such-divergence" in str(err.value)


def test_cancel_before_submit_stops_the_worker() -> None:
    job = TableJob()
    job.cancel()
    assert job.returncode is not None
    job.cancel()  # again: a no-op
