"""Everything on the device side of the link: controller, phase estimation, simulator, network."""
