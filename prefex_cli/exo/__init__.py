"""Everything on the device side of the link, and the interface a session drives it by.

``device.py``: the Exoskeleton and Acquisition interfaces (public: what a plug-in implements).
``plugins.py``: the entry-point groups ``prefex.exoskeletons`` and ``prefex.hardware``;
``builtin.py``: prefex's own sim, tcp and hardware plug-ins. ``sim/``: the simulated person and
device (walker, gait-phase estimation, the 500 Hz controller). ``hardware/``: the device kit
around a hardware backend's physical I/O. ``link/``: the wire protocol and the host's network
client. ``server/``: the reference device, the simulator or the kit behind the wire protocol
(``prefex exo serve [--hardware]``).

May import: the ground floor and the domain's profiles (torque profiles, lobe shape, safety
limits), never the protocol: a device runs on a DeviceSpec (device.py), which the session
builds from the protocol (session/device_spec.py). Never session/, log/, learning/ or
analysis/.
"""
