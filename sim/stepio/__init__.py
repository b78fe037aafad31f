"""Step backends: how an action's control steps are run below whoever asked for them
(base.py), through pybullet's C API from compiled code (capi.py, its platform's assumptions in
capi_platform.py) or through pybullet's Python functions (pyapi.py); choice.py picks one when
a world is built."""
