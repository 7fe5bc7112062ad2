"""The live tests need Foxglove's SDK and a WebSocket client (the ``test`` extra has both)."""

import pytest

pytest.importorskip("foxglove")
pytest.importorskip("websockets")
