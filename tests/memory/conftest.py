"""Fixtures for the memory tests."""

from __future__ import annotations

import pytest
from chroma_helpers import ChromaServer


@pytest.fixture(scope="module")
def chroma_server(tmp_path_factory):
    srv = ChromaServer(tmp_path_factory.mktemp("chroma") / "data").start()
    yield srv
    srv.stop()
