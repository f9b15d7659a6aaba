"""Leg models of the simulator, one per module behind one interface (base.LegModel)."""
