"""Live viewing in Foxglove (``--foxglove``): every channel of the session file, published as it
is written, and a few derived live-only channels made for the eye.

``foxglove.py`` loads Foxglove's SDK (the ``live`` extra, imported only when ``--foxglove`` is
given) and runs its WebSocket server: it is the session writer's live sink (log/sink.py).
``derived.py`` makes the live-only channels (the active profile's lobe curve, the last stride
of each leg on the gait phase, the comparison's countdown). docs/foxglove.md lists them and the
layout in foxglove/prefex-layout.json.

May import: the ground floor, the domain and log/. Never exo/, session/ or analysis/.
"""
