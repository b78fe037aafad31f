"""What the fault cases share: running `grounding` as a user would (in its own process, with
faults injected, on a full disk, as a user without write permission), a snapshot of a folder
to tell that nothing in it changed, and the ways of damaging a file.

Disk-full goes through a small tmpfs where this machine lets the tests mount one (root), and
through the ``enospc@`` fault of ``inject/sitecustomize.py`` elsewhere.  Permission errors need
a process the file system says no to: as root, the command runs without the capability to
override file permissions (``setpriv``), so a folder of mode 0555 refuses it as it would
refuse any user.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import resource
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

INJECT = Path(__file__).parent / "inject"
# root without the capabilities that override file permissions
NO_OVERRIDE = ["setpriv", "--bounding-set", "-dac_override,-dac_read_search"]
TIMEOUT_S = 300  # a hang fails the case instead of the whole suite; never a timed assertion


@dataclass
class Result:
    code: int
    stdout: str
    stderr: str

    @property
    def first_line(self) -> str:
        lines = self.stderr.strip().splitlines()
        return lines[0] if lines else ""


def grounding(*args: str, faults: tuple[str, ...] = (), obey_modes: bool = False,
              env: dict[str, str] | None = None, stdin: bytes | None = None,
              descriptors: int = 0, timeout: float = TIMEOUT_S) -> Result:
    """`grounding ARGS` in its own process; ``faults`` reach it and every worker it starts;
    ``obey_modes``: file modes apply to it even if the tests run as root; ``env``: more of
    its environment; ``stdin``: its standard input; ``descriptors``: its limit of open files
    (``ulimit -n``)."""
    environment = dict(os.environ, **(env or {}))
    if faults:
        environment.update(PYTHONPATH=str(INJECT), GROUNDING_FAULTS=",".join(faults))
    prefix = NO_OVERRIDE if obey_modes and os.geteuid() == 0 else []
    if prefix and shutil.which(prefix[0]) is None:
        pytest.skip("root, and no setpriv to run without overriding file modes")

    def limit() -> None:
        if descriptors:
            resource.setrlimit(resource.RLIMIT_NOFILE, (descriptors, descriptors))

    done = subprocess.run([*prefix, sys.executable, "-m", "grounding.cli.main", *args],
                          env=environment, capture_output=True, timeout=timeout,
                          input=stdin, preexec_fn=limit if descriptors else None)
    return Result(done.returncode, done.stdout.decode(errors="replace"),
                  done.stderr.decode(errors="replace"))


def grounding_here(*args: str) -> Result:
    """`grounding ARGS` in this process (for input refused before any work: no start-up)."""
    from grounding.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as e:  # argparse
            code = int(e.code or 0)
    return Result(code, out.getvalue(), err.getvalue())


# ---------------------------------------------------------------------- nothing changed
def snapshot(*roots: Path) -> dict[str, str]:
    """Every file under ``roots``: its path and the SHA-256 of its bytes."""
    out = {}
    for root in roots:
        for p in sorted(Path(root).rglob("*")):
            if p.is_file() and not p.is_symlink():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def changed(before: dict[str, str], after: dict[str, str]) -> list[str]:
    """The files of ``before`` that are gone or differ in ``after``."""
    return [p for p, h in before.items() if after.get(p) != h]


def temporaries(*roots: Path) -> list[str]:
    """Temporary files (grounding.core.files.temp_name) left anywhere under ``roots``."""
    return [str(p) for root in roots for p in Path(root).rglob(".*.tmp")]


# ---------------------------------------------------------------------- damage
def flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x01
    path.write_bytes(bytes(data))


def replace_once(path: Path, old: bytes, new: bytes) -> None:
    data = path.read_bytes()
    assert data.count(old) == 1, (path, old)
    path.write_bytes(data.replace(old, new))


def cut(path: Path, size: int) -> None:
    path.write_bytes(path.read_bytes()[:size])


def rewrite_log(src: Path, dst: Path, *, metadata=None, chunk_size: int = 1 << 20,
                chunked: bool = True, metadata_last: bool = False, library: str = "",
                **options) -> Path:
    """``src`` written again message by message by mcap's own Writer, as a standard tool
    (``mcap filter``, ``mcap recover``) would write it: its chunks ``chunk_size`` bytes (or
    none), its metadata records after the messages (``metadata_last``), ``library`` in its
    header (default mcap's own), CRCs on unless ``options`` say not; ``metadata(records)``
    may change the metadata records first (a dict of name -> dict); ``options`` go to the
    Writer."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        if metadata is not None:
            metadata(records)
        w = Writer(out, chunk_size=chunk_size, use_chunking=chunked,
                   compression=CompressionType.ZSTD,
                   **({"enable_crcs": True, "enable_data_crcs": True} | options))
        w.start(profile="ros2", library=library or "mcap rewrite (tests/faults)")
        if not metadata_last:
            for name, record in records.items():
                w.add_metadata(name, record)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding,
                                                       schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id],
                    channel.metadata)
            w.add_message(channels[channel.id], message.log_time, message.data,
                          message.publish_time, message.sequence)
        if metadata_last:
            for name, record in records.items():
                w.add_metadata(name, record)
        w.finish()
    return dst


# ---------------------------------------------------------------------- disks
def can_mount() -> bool:
    probe = Path(tempfile.mkdtemp(prefix="tmpfs-probe-"))
    try:
        ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(probe)],
                            capture_output=True).returncode == 0
        if ok:
            subprocess.run(["umount", str(probe)], check=True)
        return ok
    except OSError:
        return False
    finally:
        probe.rmdir()


@contextlib.contextmanager
def small_disk(where: Path, free_kb: int, mount: bool, only: str = ""
               ) -> Iterator[tuple[Path, tuple]]:
    """A folder with about ``free_kb`` KiB free (0: full), and the faults a command needs to
    see it so: none on a real tmpfs, ``enospc@`` where none could be mounted (then every
    write under the folder fails, or those of files named ``only``, whatever their size)."""
    where.mkdir(parents=True)
    if not mount:
        yield where, (f"enospc@{only or where}",)
        return
    size_kb = free_kb + 64
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kb}k,mode=0777", "tmpfs",
                    str(where)], check=True)
    try:
        filler = where / ".filler"
        with open(filler, "wb") as f:  # leave free_kb: fill the rest
            with contextlib.suppress(OSError):
                f.write(b"\0" * (64 << 10))
                f.flush()
        yield where, ()
    finally:
        subprocess.run(["umount", "-l", str(where)], check=True)


def read_only(folder: Path) -> Path:
    """``folder`` (made if absent) with mode 0555: nothing can be created in it."""
    folder.mkdir(parents=True, exist_ok=True)
    folder.chmod(0o555)
    return folder
