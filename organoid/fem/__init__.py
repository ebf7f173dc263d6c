"""DOLFINx finite-element model of the organoid (Section 5).  Needs Debian's DOLFINx 0.5."""
