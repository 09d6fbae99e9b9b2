"""The simulated world: scenario files and parameters, the rules (geometry, lasers, observations,
collisions, capture, rewards), the arena's geodetic frame and the PettingZoo environment."""
