"""The SHA-256 of a log's /step payloads, in log order: what "byte-identical step data" means.

A refactor or a speed-up must leave it unchanged at a fixed seed and config (docs/ARCHITECTURE.md,
"Performance budget").  Only the CDR payloads are hashed, not the file: the file also carries
package
versions and chunk boundaries, which may change without the science changing.

    python tools/payload_hash.py runs/a runs/b     # every rep-*.mcap of each run folder
    python tools/payload_hash.py runs/a/rep-000.mcap
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

from mcap.reader import make_reader


def payload_hash(log: Path, topic: str = "/step") -> tuple[str, int]:
    digest, n = hashlib.sha256(), 0
    with open(log, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=[topic],
                                                                log_time_order=True):
            if channel.topic == topic:
                digest.update(message.data)
                n += 1
    return digest.hexdigest(), n


def logs(path: Path) -> list[Path]:
    return sorted(path.glob("rep-*.mcap")) if path.is_dir() else [path]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", type=Path, help="run folders or .mcap logs")
    parser.add_argument("--topic", default="/step")
    args = parser.parse_args(argv)
    for path in args.paths:
        for log in logs(path):
            h, n = payload_hash(log, args.topic)
            print(f"{h}  {n:>9} messages  {log}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
