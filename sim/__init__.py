"""The simulated world: robot body, URDF, world, motors, demonstrator programs."""

from .quiet import quiet as _quiet

with _quiet(2):  # pybullet prints its build time on stderr at import
    import pybullet  # noqa: F401
