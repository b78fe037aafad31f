"""The console script's exit (``cli.main.entry``) skips the interpreter's teardown but loses
nothing: every byte printed reaches its reader, the exit handlers run, the exit status is
main's, and a thread still running is waited for as the interpreter's own exit waits."""

import subprocess
import sys

ENTRY = ("import atexit, sys, threading, time\n"
         "from grounding.cli.main import entry\n"
         "mark = sys.argv[1]\n"
         "atexit.register(lambda: open(mark, 'w').write('handlers ran'))\n"
         "if sys.argv[2] == 'thread':\n"
         "    def late():\n"
         "        time.sleep(0.3)\n"
         "        open(mark + '.thread', 'w').write('thread done')\n"
         "    threading.Thread(target=late).start()\n"
         "sys.argv = ['grounding', *sys.argv[3:]]\n"
         "entry()\n")


def _entry(tmp_path, mode: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", ENTRY, str(tmp_path / "mark"), mode, *args],
                          capture_output=True, text=True, timeout=120)


def test_the_console_exit_flushes_the_output_and_runs_the_exit_handlers(tmp_path):
    r = _entry(tmp_path, "alone", "urdf")
    assert r.returncode == 0, r.stderr
    assert r.stdout.rstrip().endswith("</robot>") and r.stdout.count("<robot ") == 1
    assert (tmp_path / "mark").read_text() == "handlers ran"


def test_the_console_exit_status_is_mains(tmp_path):
    r = _entry(tmp_path, "alone", "analyze", str(tmp_path / "no-such-run"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert (tmp_path / "mark").read_text() == "handlers ran"


def test_the_console_exit_waits_for_a_thread_still_running(tmp_path):
    r = _entry(tmp_path, "thread", "urdf")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "mark.thread").read_text() == "thread done"
    assert (tmp_path / "mark").read_text() == "handlers ran"
