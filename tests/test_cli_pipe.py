"""A reader that closes the pipe early (`grounding demo GRAB --json | head -3`) ends the
command quietly, with no traceback."""

import subprocess
import sys


def test_a_closed_pipe_is_not_a_traceback():
    code = ("import sys; from grounding.cli.main import main; sys.exit(main(sys.argv[1:]))")
    shell = (f"'{sys.executable}' -c '{code}' demo GRAB CARRY PULL --json | head -1 >/dev/null")
    for _ in range(3):  # the break lands on a different write each time
        r = subprocess.run(["bash", "-c", shell], capture_output=True, text=True, timeout=60)
        assert "Traceback" not in r.stderr, r.stderr
