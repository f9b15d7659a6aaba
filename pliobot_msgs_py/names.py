"""Names of the contract that the pure cores need too (no ROS import)."""

LEG_COUNT = 4
ACTUATORS_PER_LEG = 2
ACTUATOR_NAMES: tuple[str, ...] = tuple(
    f"leg{leg}_p{p}" for leg in range(1, LEG_COUNT + 1) for p in range(1, ACTUATORS_PER_LEG + 1)
)
"""leg1_p1, leg1_p2, ..., leg4_p2: index 2*(leg-1) + (p-1). Legs: 1 front-right, 2 rear-right,
3 front-left, 4 rear-left (docs/design.md section 3)."""

FOOT_NAMES: tuple[str, ...] = tuple(f"leg{leg}_foot" for leg in range(1, LEG_COUNT + 1))
"""leg1_foot .. leg4_foot: the feet in leg order (/pliobot/foot_contacts)."""

WORLD_FRAME = "world"
BASE_FRAME = "base_link"
