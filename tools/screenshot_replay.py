"""Screenshots of a replay (.rrd) or a ROS 2 export (.mcap) from a headless rerun viewer, at
chosen points of its timeline.

``rerun --headless --screenshot-to`` shoots as soon as the first frame is painted, often before the
recording has arrived (a "Loading…" screen, or only some of the entities).  This drives the viewer
through ``rerun.experimental.ViewerClient`` instead: it starts a headless viewer of the given
window size on a free port, opens the file, waits until the viewer reports that nothing is loading
any more, moves the time cursor, lets the viewer paint, and saves one PNG per time point.

    python tools/screenshot_replay.py /tmp/vis/carry.rrd --at 0.5 1 --out /tmp/vis/carry
    # -> /tmp/vis/carry-050.png, /tmp/vis/carry-100.png (fractions of the step timeline)
    python tools/screenshot_replay.py replay.rrd --step 751349 --view 3d --eye 3,-3.5,1.8 \\
        --look 0.8,-2.5,0.5 --out /tmp/vis/imitator_close
    python tools/screenshot_replay.py ros2-rep000-TEST.mcap --view 3d --maximize --at 0.1 0.6

An .mcap is opened as it is, by the viewer's own MCAP importer (what ``rerun FILE.mcap`` does),
so the shot shows what a user of the file sees; its timeline is ``message_log_time`` (the log
time), and fractions of it are the default way to seek.

Needs a graphics stack the viewer can render on (Mesa's lavapipe is enough: Debian's
mesa-vulkan-drivers).  XDG_RUNTIME_DIR is set to a private temporary folder if unset.  Not a test
and not run by one: it starts a viewer process (and ends only that one).
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _vector(text: str) -> list[float]:
    values = [float(v) for v in text.split(",")]
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected x,y,z, not {text!r}")
    return values


def _viewer_exe() -> str:
    beside = Path(sys.executable).parent / "rerun"
    return str(beside) if beside.is_file() else "rerun"


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(__doc__.split("\n\n")[1:]),
    )
    ap.add_argument("rrd", type=Path, help="the .rrd (or .mcap) file to open")
    ap.add_argument("--out", type=Path, default=None,
                    help="PNG path prefix; '-<point>.png' is appended (default: beside the .rrd)")
    ap.add_argument("--at", type=float, nargs="*", default=None, metavar="F",
                    help="points as fractions of the timeline's range, 0..1 (default: 0.5 1)")
    ap.add_argument("--step", type=int, nargs="*", default=None, metavar="N",
                    help="points as values of the timeline instead (e.g. control steps)")
    ap.add_argument("--timeline", default=None,
                    help="timeline to seek on (default: step; message_log_time for an .mcap)")
    ap.add_argument("--window-size", default="1400x900", help="viewer size in points")
    ap.add_argument("--view", choices=("all", "3d"), default="all",
                    help="the whole viewer, or the 3D view only")
    ap.add_argument("--maximize", action="store_true",
                    help="with --view 3d: maximize the 3D view first (a file without a blueprint "
                         "of its own, such as an .mcap, gives it one small cell of a grid)")
    ap.add_argument("--eye", type=_vector, metavar="X,Y,Z", help="override the 3D camera position")
    ap.add_argument("--look", type=_vector, metavar="X,Y,Z", help="override the 3D look target")
    ap.add_argument("--tab", type=int, metavar="I",
                    help="show tab I (0, 1, …) of each tab container (the replay's plot tabs: "
                         "0 angles, 1 output/target/error, 2 hidden units)")
    ap.add_argument("--settle", type=float, default=1.0,
                    help="seconds to let the viewer paint after moving the cursor (default 1)")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for loading")
    args = ap.parse_args()

    import numpy as np
    from rerun.experimental import ViewerClient

    rrd = args.rrd.resolve()
    if not rrd.is_file():
        ap.error(f"{rrd}: no such file")
    if args.timeline is None:
        args.timeline = "message_log_time" if rrd.suffix == ".mcap" else "step"
    prefix = args.out if args.out is not None else rrd.with_suffix("")
    if "XDG_RUNTIME_DIR" not in os.environ:
        os.environ["XDG_RUNTIME_DIR"] = tempfile.mkdtemp(prefix="xdg-")  # 0700
    port = _free_port()
    log_path = Path(tempfile.gettempdir()) / f"screenshot_replay-{port}.log"
    with open(log_path, "w") as log:
        viewer = subprocess.Popen(
            [_viewer_exe(), "--headless", "--window-size", args.window_size,
             "--port", str(port), "--hide-welcome-screen"],
            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
                client.get_state()
                break
            except Exception:
                if viewer.poll() is not None or time.monotonic() > deadline:
                    print(f"the viewer did not start; see {log_path}", file=sys.stderr)
                    return 1
                time.sleep(0.2)

        opened = client.open(str(rrd))
        store = opened.store_ids[0] if opened.store_ids else None
        deadline = time.monotonic() + args.timeout
        while True:
            state = client.get_state()
            recs = [r for r in state.recordings if r.store_id == (store or state.active_recording)]
            timelines = {t.name: t for t in recs[0].timelines} if recs else {}
            tl = timelines.get(args.timeline)
            if not state.loading and tl is not None and tl.end is not None:
                break
            if time.monotonic() > deadline:
                print(f"still loading after {args.timeout:.0f} s: {state.loading}", file=sys.stderr)
                return 1
            time.sleep(0.2)
        store = recs[0].store_id
        print(f"loaded {rrd.name}: {args.timeline} {tl.start}..{tl.end}")

        view_3d = next((v.view_id for v in client.get_state().views if v.view_class == "3D"),
                       None)
        if args.eye or args.look or args.tab is not None or args.maximize:
            bp = client.get_blueprint(store_id=store)
            eyes = [v for v in bp.blueprint.values() if "EyeControls3D" in v]
            if (args.eye or args.look) and not eyes and view_3d is not None:
                # a file without a blueprint of its own (an .mcap): its 3D view gets one
                eyes = [{"EyeControls3D": {"eye_up": [0.0, 0.0, 1.0]}}]
                bp.blueprint[f"/view/{view_3d}/EyeControls3D"] = eyes[0]
            for value in eyes:
                if args.eye:
                    value["EyeControls3D"]["position"] = args.eye
                if args.look:
                    value["EyeControls3D"]["look_target"] = args.look
            for value in bp.blueprint.values():
                box = value.get("ContainerBlueprint", {})
                if args.tab is not None and box.get("container_kind") == "Tabs":
                    tabs = box.get("contents", [])
                    if not 0 <= args.tab < len(tabs):
                        print(f"no tab {args.tab}: the tabs are 0..{len(tabs) - 1}",
                              file=sys.stderr)
                        return 1
                    box["active_tab"] = tabs[args.tab]
            if args.maximize and view_3d is not None:
                bp.blueprint["/viewport"]["ViewportBlueprint"]["maximized"] = str(view_3d)
            client.set_blueprint(bp.blueprint, store_id=store)

        view_id = view_3d if args.view == "3d" else None

        if args.step:
            points = [(int(s), str(s)) for s in args.step]
        else:
            fracs = args.at if args.at else [0.5, 1.0]
            points = [(round(tl.start + f * (tl.end - tl.start)), f"{round(f * 100):03d}")
                      for f in fracs]
        for value, name in points:
            if tl.time_type == "sequence":
                client.set_time(args.timeline, sequence=value, play_state="paused",
                                recording=store)
            else:  # a duration or timestamp timeline: the values are nanoseconds
                key = "duration" if tl.time_type == "duration" else "timestamp"
                client.set_time(args.timeline, play_state="paused", recording=store,
                                **{key: np.timedelta64(value, "ns") if key == "duration"
                                   else np.datetime64(value, "ns")})
            time.sleep(args.settle)
            out = Path(f"{prefix}-{name}.png").resolve()
            client.save_screenshot(str(out), view_id=view_id)
            print(f"{args.timeline} {value}: {out}")
        problems = [f"{v.name}: {r.severity} {r.summary}"
                    for v in client.get_state().views for r in v.reports]
        for p in problems:
            print("view report:", p)
        return 0
    finally:
        try:
            os.killpg(viewer.pid, signal.SIGTERM)
            viewer.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            viewer.kill()


if __name__ == "__main__":
    sys.exit(main())
