"""The simulated world: robot body, URDF, world, motors, demonstrator programs."""

import os as _os


def _import_pybullet_quietly() -> None:
    """pybullet prints its build time on stderr at import; a CLI's stderr is for errors."""
    try:
        fd = _os.dup(2)
    except OSError:  # no stderr at all
        import pybullet  # noqa: F401
        return
    try:
        with open(_os.devnull, "w") as null:
            _os.dup2(null.fileno(), 2)
            import pybullet  # noqa: F401
    finally:
        _os.dup2(fd, 2)
        _os.close(fd)


_import_pybullet_quietly()
