#!/usr/bin/env python3
"""Dev check (not run in CI): open a hilqr recording with the MCAP authors' Python reader.

    pip install mcap zstandard
    python3 record/scripts/check_mcap.py out/demo/run.mcap

Prints per-topic message counts, the schema of each channel, and checks that every message has
the size its channel declares. Exits non-zero if the file cannot be read or a size is wrong.
"""
import sys
from collections import Counter

from mcap.reader import make_reader


def main(path: str) -> int:
    counts, bad = Counter(), 0
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] += 1
            if len(message.data) != int(channel.metadata["size"]):
                bad += 1
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            print(f"{ch.topic:28s} {counts[ch.topic]:7d} msgs  encoding={ch.message_encoding}  schema={schema.name}")
        profile = reader.get_header().profile
    print(f"profile={profile} messages={sum(counts.values())} size_mismatches={bad}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
