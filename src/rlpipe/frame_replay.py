"""Replay for stacked pixel observations (Atari): each env step's newest frame is stored once, as
uint8, and the stacks of 4 are rebuilt when a minibatch is drawn (frame deduplication).

Per 1M transitions: stored naively (observation and next observation, 8 frames of 84x84) 56 GB;
TorchRL's frames-once replay (`CatFrames.make_rb_transform_and_sampler`: two frames a row, a
`SliceSampler` slice of 4 rows per transition, no members) 14 GB; here a row holds one frame
(7,056 bytes) and its transition's action, reward and end flags, 7.1 GB per member (`row_bytes`).

Layout: one ring of rows per env copy ("stream"), [streams, rows], member-major (member k's copies
are streams k*C .. k*C+C-1, as the collector lays out its [copies, time] batches). Row t of a stream
holds the frame of step t's observation, `start` where that observation begins an episode (a reset),
and the step's action, reward and end flags. Rebuilt from a stream:
- step t's observation stacks the frames of rows t-3..t, each row before the episode's start
  replaced by the start row (CatFrames' "same" padding at a reset);
- its next observation stacks rows t-2..t and row t+1. Where step t ended its episode, the ring
  holds the frame it ended on in an extra `phantom` row after t, never drawn itself, and the next
  episode starts after it. (A termination's target does not bootstrap, but a truncation's does,
  and one row per episode is cheap: every next observation is then the env's exactly.)
A resumed run's copies start new episodes (ALE has no saved state here): the newest row's next
frame, kept as `pending`, becomes a phantom row, and the next write starts an episode.

Draws: for each member, `batch_size` rows uniform over its copies, then over each copy's rows,
excluding its newest row (no next frame yet) and, once the ring has wrapped, its 3 oldest (their
history is overwritten); a draw of a phantom row is redrawn. The torch RNG draws (checkpointed with
the run). Not supported here: prioritized replay and n-step returns (a one-line error)."""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase

from rlpipe import replay
from rlpipe.errors import ConfigError

END_KEYS = ["terminated", "truncated", "done"]
GiB = 1024 ** 3


def _prefix(t: torch.Tensor, n: int) -> torch.Tensor:
    """`t[:n]` of a contiguous tensor on a storage of only those bytes: `torch.save` writes a view's
    whole storage, and a ring's unfilled rows are not worth gigabytes of disk."""
    start, row = t.storage_offset() * t.element_size(), t[0].numel() * t.element_size()
    storage = t.untyped_storage()[start:start + n * row]  # shares the ring's memory: no copy
    return torch.empty(0, dtype=t.dtype, device=t.device).set_(storage, 0, (n, *t.shape[1:]))


class FrameReplayBuffer:
    """FIFO replay of stacked-frame transitions for `members` independent members, `capacity` rows
    each (a row per env step, and a phantom row per episode end). The interface the trainer and
    `Agent` use of TorchRL's replay buffers: `extend`, `sample`, `state_dict`, `load_state_dict`,
    `len`. Why not a TorchRL `Storage` under a `TensorDictReplayBuffer`: a draw reads 5 rows a
    transition chosen by episode boundaries, which a storage indexed by its sampler cannot express.
    Checkpoints save it in a file of its own, the newest only (rlpipe/run_directory.py)."""

    saved_apart = True

    def __init__(self, capacity: int, batch_size: int, updates_per_batch: int, members: int,
                 frame_shape: tuple[int, ...], stack: int, action_shape: tuple[int, ...], action_dtype: torch.dtype,
                 extra_keys: tuple[str, ...] = (), device: str = "cpu", memory: int | None = None):
        self.capacity, self.members, self.stack = capacity, members, stack
        self.draw_size = batch_size * updates_per_batch  # per member and draw
        self.frame_shape, self.device = tuple(frame_shape), torch.device(device)
        self.action_shape, self.action_dtype = tuple(action_shape), action_dtype
        self.end_keys = END_KEYS + [k for k in extra_keys if k not in END_KEYS]
        action_bytes = (max(1, int(torch.Size(self.action_shape).numel()))
                        * torch.empty((), dtype=action_dtype).element_size())
        # frame, action, float32 reward, the end flags, start and phantom
        self.row_bytes = int(torch.Size(self.frame_shape).numel()) + action_bytes + 4 + len(self.end_keys) + 2
        if memory is not None or self.device.type == "cpu":
            replay.check_memory(self.row_bytes, capacity, members, "frame replay", memory)
        self.streams: int | None = None  # set by the first batch: members x copies

    def _allocate(self, streams: int) -> None:
        if streams % self.members:
            raise RuntimeError(f"FrameReplayBuffer: {streams} env copies for {self.members} members")
        copies = streams // self.members
        if self.capacity % copies:
            raise ConfigError(f"algo.buffer_size={self.capacity} must be a multiple of env.num_envs={copies} "
                              "with pixel observations (a ring of rows per env copy)")
        self.streams, self.copies, self.rows = streams, copies, self.capacity // copies
        shape, dev = (streams, self.rows), self.device
        # torch.empty: the kernel commits pages as rows are written, so an unfilled ring costs nothing.
        self.frames = torch.empty(*shape, *self.frame_shape, dtype=torch.uint8, device=dev)
        self.data = TensorDict({"action": torch.zeros(*shape, *self.action_shape, dtype=self.action_dtype, device=dev),
                                "reward": torch.zeros(*shape, 1, device=dev),
                                **{k: torch.zeros(*shape, 1, dtype=torch.bool, device=dev) for k in self.end_keys}},
                               batch_size=shape, device=dev)
        self.start = torch.zeros(shape, dtype=torch.bool, device=dev)
        self.phantom = torch.zeros(shape, dtype=torch.bool, device=dev)
        self.pos = torch.zeros(streams, dtype=torch.long, device=dev)  # where each stream writes next
        self.count = torch.zeros(streams, dtype=torch.long, device=dev)  # rows filled, at most `rows`
        self.pending = torch.zeros(streams, *self.frame_shape, dtype=torch.uint8, device=dev)
        self.next_starts = torch.ones(streams, dtype=torch.bool, device=dev)  # the next write begins an episode

    def __len__(self) -> int:
        return 0 if self.streams is None else int(self.count.sum())

    def extend(self, batch: TensorDictBase) -> None:
        """A collector batch [copies, time], member-major, with stacked `observation`s; or [time] from
        a lone unbatched env (one member, `env.num_envs=1`)."""
        if batch.ndim == 1:
            batch = batch.unsqueeze(0)
        if batch.ndim != 2:
            raise RuntimeError(f"FrameReplayBuffer takes [copies, time] batches, not {list(batch.shape)}")
        if self.streams is None:
            self._allocate(batch.shape[0])
        streams, steps = batch.shape
        nxt = batch["next"]
        done = nxt["done"].reshape(streams, steps)
        cut = done  # an episode's last step: its next frame gets a phantom row (row t+1 starts the next one)
        offset = torch.arange(steps, device=self.device) + torch.cumsum(cut.long(), 1) - cut.long()
        dest = (self.pos.unsqueeze(1) + offset) % self.rows  # [streams, steps]
        lane = torch.arange(streams, device=self.device).unsqueeze(1).expand(streams, steps)

        self.frames[lane, dest] = batch["observation"][:, :, -1].to(self.device)
        start = torch.cat([self.next_starts.unsqueeze(1), done[:, :-1]], 1)
        self.start[lane, dest], self.phantom[lane, dest] = start, False
        row = TensorDict({"action": batch["action"], "reward": nxt["reward"],
                          **{k: nxt[k] for k in self.end_keys}}, batch_size=[streams, steps]).to(self.device)
        self.data[lane, dest] = row
        if cut.any():
            s, t = cut.nonzero(as_tuple=True)
            after = (dest[s, t] + 1) % self.rows
            self.frames[s, after] = nxt["observation"][s, t, -1].to(self.device)
            self.phantom[s, after], self.start[s, after] = True, False
        written = steps + cut.long().sum(1)
        self.pos = (self.pos + written) % self.rows
        self.count = torch.clamp(self.count + written, max=self.rows)
        self.pending.copy_(nxt["observation"][:, -1, -1])  # a copy: a view would keep the whole batch
        self.next_starts = done[:, -1].clone()

    def sample(self) -> TensorDictBase:
        """`batch_size x updates_per_batch` transitions of each member, member-major."""
        if self.streams is None:
            raise RuntimeError("Cannot sample from an empty storage.")
        lo = torch.where(self.count == self.rows, 3, 0)  # a wrapped ring's 3 oldest rows lack their history
        span = self.count - 1 - lo  # drawable ages lo .. count-2 (the newest row has no next frame yet)
        if bool((span < 1).any()):
            raise RuntimeError("FrameReplayBuffer: too few rows to draw from (the random warm-up fills it)")
        n = self.draw_size
        member = torch.arange(self.members, device=self.device).repeat_interleave(n)
        stream = member * self.copies + torch.randint(0, self.copies, (self.members * n,), device=self.device)
        t = self._draw_rows(stream, lo, span)
        while True:  # phantom rows hold next frames only: redraw them (one row per episode)
            redo = self.phantom[stream, t]
            if not bool(redo.any()):
                break
            t[redo] = self._draw_rows(stream[redo], lo, span)
        return self._transitions(stream, t)

    def _draw_rows(self, stream: torch.Tensor, lo: torch.Tensor, span: torch.Tensor) -> torch.Tensor:
        age = lo[stream] + (torch.rand(stream.shape, dtype=torch.float64, device=self.device) * span[stream]).long()
        oldest = (self.pos - self.count) % self.rows
        return (oldest[stream] + age) % self.rows

    def _transitions(self, stream: torch.Tensor, t: torch.Tensor) -> TensorDictBase:
        # The stack's rows, newest first: back one row at a time until the episode's start row.
        rows = [t]
        for _ in range(self.stack - 1):
            prev = rows[-1]
            rows.append(torch.where(self.start[stream, prev], prev, (prev - 1) % self.rows))
        base = stream * self.rows
        frames = self.frames.view(-1, *self.frame_shape)
        picked = frames.index_select(0, (base.unsqueeze(1) + torch.stack(rows[::-1], 1)).reshape(-1))
        picked = picked.view(-1, self.stack, *self.frame_shape)
        upcoming = frames.index_select(0, base + (t + 1) % self.rows).unsqueeze(1)
        row = self.data.view(-1).apply(lambda x: x.index_select(0, base + t), batch_size=t.shape)
        nxt = {"observation": torch.cat([picked[:, 1:], upcoming], 1), "reward": row["reward"],
               **{k: row[k] for k in self.end_keys}}
        return TensorDict({"observation": picked, "action": row["action"], "next": nxt}, batch_size=t.shape,
                          device=self.device)

    def state_dict(self) -> dict[str, Any]:
        if self.streams is None:
            return {"streams": None}
        # Rows never written are not saved: until the ring wraps, every stream fills from row 0.
        filled = int(self.count.max())

        def rows(t: torch.Tensor) -> list[torch.Tensor]:
            return [_prefix(t[s], filled) for s in range(self.streams)]

        return {"streams": self.streams, "frames": rows(self.frames),
                "data": {k: rows(v) for k, v in self.data.items()},
                "start": rows(self.start), "phantom": rows(self.phantom), "pos": self.pos,
                "count": self.count, "pending": self.pending, "next_starts": self.next_starts}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores the rows; the run's env copies then start new episodes, so each stream's newest
        row gets its next frame (`pending`) as a phantom row and the next write starts an episode.
        Stream by stream: from a memory-mapped file (`run_directory.load_replay`) the saved rows are
        read into the ring without a second copy in memory."""
        if state["streams"] is None:
            return
        self._allocate(state["streams"])
        for s in range(self.streams):
            filled = state["frames"][s].shape[0]
            self.frames[s, :filled] = state["frames"][s]
            for k, v in state["data"].items():
                self.data[k][s, :filled] = v[s]
            self.start[s, :filled], self.phantom[s, :filled] = state["start"][s], state["phantom"][s]
        self.pos, self.count = state["pos"].clone(), state["count"].clone()
        lane = torch.arange(self.streams, device=self.device)
        self.frames[lane, self.pos] = state["pending"]
        self.phantom[lane, self.pos], self.start[lane, self.pos] = True, False
        self.pos = (self.pos + 1) % self.rows
        self.count = torch.clamp(self.count + 1, max=self.rows)
        self.next_starts = torch.ones(self.streams, dtype=torch.bool, device=self.device)
