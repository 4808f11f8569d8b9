"""Stage 6, axle: two corners, the body fixed, an anti-roll bar; the axle-level K&C events
(parallel, opposite, single wheel travel and roll at constant axle load)."""

__all__: list[str] = []
