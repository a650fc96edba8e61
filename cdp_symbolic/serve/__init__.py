"""Live sessions: ``cdp serve``'s service, store, page and text matching (docs/live.md).

The web framework (FastAPI, uvicorn) is imported only by :mod:`.app` and the command;
the store, the study files, the text matching and the exports need none of it.
"""
