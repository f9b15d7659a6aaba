"""Independent models that check the simulator (not used by it)."""
