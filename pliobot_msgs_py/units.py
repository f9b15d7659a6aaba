"""The unit a parameter's name ends in: `length_m` is in m, `rate_limit_m_per_s` in m/s.

Every quantity's name carries its unit as a suffix, spelled as `UNIT_SUFFIXES` lists; `unit_of`
reads it back (the nodes' --help shows it beside each parameter):

    unit_of("node.command_timeout_s")          # 's'
    unit_of("controller.kp_m_per_deg")         # 'm/deg'
    unit_of("controller.gait")                 # None: a choice, a flag, a count or a ratio
"""

from __future__ import annotations

UNIT_SUFFIXES = {
    "_m": "m",
    "_cm": "cm",
    "_s": "s",
    "_hz": "Hz",
    "_rad": "rad",
    "_mrad": "mrad",
    "_deg": "deg",
    "_kg": "kg",
    "_pa": "Pa",
    "_n": "N",
    "_nm": "N m",
    "_ticks": "ticks",
    "_m_per_s": "m/s",
    "_m_per_s2": "m/s^2",
    "_cm_per_s": "cm/s",
    "_m_per_v": "m/V",
    "_v_per_m": "V/m",
    "_kg_per_m3": "kg/m^3",
    "_n_per_m": "N/m",
    "_m_per_n": "m/N",
    "_nm_per_rad": "N m/rad",
    "_n_s_per_m": "N s/m",
    "_n_s_per_cm": "N s/cm",
    "_n_per_cm_pow_e": "N/cm^e",  # e: the contact's force exponent
    "_m_per_deg": "m/deg",
    "_m_per_deg_s": "m/(deg s)",
    "_m_s_per_deg": "m s/deg",
}
"""Name suffix -> unit, as a reader writes it. A name takes the longest suffix it ends in
(`kd_m_s_per_deg` is in m s/deg, not deg)."""

_BY_LENGTH = sorted(UNIT_SUFFIXES, key=len, reverse=True)


def unit_of(name: str) -> str | None:
    """The unit of the quantity `name` (a dotted parameter name or a bare one), from the longest
    suffix of UNIT_SUFFIXES it ends in; None for a name without one."""
    bare = name.rsplit(".", 1)[-1]
    for suffix in _BY_LENGTH:
        if bare.endswith(suffix) and len(bare) > len(suffix):
            return UNIT_SUFFIXES[suffix]
    return None


NS_PER_S = 1_000_000_000
"""Nanoseconds in a second: stamps and sim time are integer ns (builtin_interfaces/Time)."""
