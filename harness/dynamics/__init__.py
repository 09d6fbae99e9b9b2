"""Fixed-wing dynamics backends. Each advances the three UAVs over one decision step; the world
(``harness.world``) owns everything else. See ``VecWorld`` for the interface."""
