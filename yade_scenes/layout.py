"""Body layout of every YADE scene: the three walls first (ids 0, 1, 2 in the order of
:data:`reference.scenes.WALLS`), then the discs in packing order. Imported by the builder, the hook and the
sampler, so that none of them imports another for it."""
from reference.scenes import WALL_AXIS, WALL_KIND, WALLS

FIRST_PARTICLE = len(WALLS)     # body id of the first disc

__all__ = ["FIRST_PARTICLE", "WALL_AXIS", "WALL_KIND", "WALLS"]
