"""Reads a W&B offline run folder back (what `wandb sync` would upload): its run id, group, config
and history rows, from the run's .wandb file. wandb 0.31 has no Python reader of its own (its core
is Go), so this follows the file's layout: a 7-byte header (":W&B", magic, version), then LevelDB
log records (32 KiB blocks, each record a 7-byte header: crc32, length, type) holding protobuf
`Record`s."""

from __future__ import annotations

import json
import struct
from pathlib import Path

from wandb.proto import wandb_internal_pb2

BLOCK = 32 * 1024
FULL, FIRST, MIDDLE, LAST = 1, 2, 3, 4


def _payloads(data: bytes):
    assert data[:4] == b":W&B", f"not a W&B run file: {data[:7]!r}"
    pos, pieces = 7, b""
    while pos + 7 <= len(data):
        left = BLOCK - pos % BLOCK
        if left < 7:  # a block's tail too short for a header is padding
            pos += left
            continue
        _crc, length, kind = struct.unpack("<IHB", data[pos:pos + 7])
        pos += 7
        if kind == 0 and length == 0:  # zero padding to the block's end
            pos += left - 7
            continue
        chunk, pos = data[pos:pos + length], pos + length
        if kind == FULL:
            yield chunk
        elif kind == FIRST:
            pieces = chunk
        elif kind == MIDDLE:
            pieces += chunk
        elif kind == LAST:
            yield pieces + chunk


def read_offline_run(folder: Path) -> dict:
    """{"id", "group", "name", "config": {key: value}, "history": [row, ...]} of one offline-run-* folder."""
    (path,) = folder.glob("run-*.wandb")
    run = {"config": {}, "history": []}
    for payload in _payloads(path.read_bytes()):
        record = wandb_internal_pb2.Record()
        record.ParseFromString(payload)
        kind = record.WhichOneof("record_type")
        if kind == "run":
            run.update(id=record.run.run_id, group=record.run.run_group, name=record.run.display_name)
        elif kind == "config":
            run["config"].update({item.key: json.loads(item.value_json) for item in record.config.update})
        elif kind == "history":
            run["history"].append({item.key or "/".join(item.nested_key): json.loads(item.value_json)
                                   for item in record.history.item})
    return run


def offline_runs(member_dir: Path) -> list[dict]:
    """A member's offline runs, oldest first (a resumed run adds a folder with the same id)."""
    return [read_offline_run(f) for f in sorted((member_dir / "wandb").glob("offline-run-*"))]
