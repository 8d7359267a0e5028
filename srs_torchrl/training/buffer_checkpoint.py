"""Incremental checkpoints of a round-robin replay buffer: each checkpoint writes only what was
added since the previous one.

A paper-scale pick-and-place job keeps a million transitions per run (about 0.3 GB per run);
rewriting all of it at every checkpoint would cost more than the checkpoints save. Instead each
checkpoint writes the transitions added since the last one as a chunk file
(``buffer_<first>_<end>.pt``, by write count) and returns a small manifest (the live chunks and
the writer's state) that goes into the trainer's checkpoint. A chunk whose slots have all been
overwritten since is dropped from the manifest and its file deleted once the checkpoint that
no longer needs it is in place; files of a job killed between a chunk and its checkpoint are
not in the manifest and are deleted on load.

Only the buffer's public API is used: ``write_count``, the ``writer``'s own
``state_dict``/``load_state_dict``, and ``storage[index]``/``storage.set``, which also grows the
storage's length, so a refilled buffer has ``len(buffer) == min(write_count, max_size)`` without
touching its internals (checked on load: a torchrl that stops doing so fails there, loudly).
The buffer's own ``state_dict``/``dumps`` would rewrite the whole storage every time.
"""
from __future__ import annotations

import os
from pathlib import Path

import torch
from torchrl.data import ReplayBuffer

__all__ = ["BufferCheckpoint"]


class BufferCheckpoint:
    """Saves and restores one ``ReplayBuffer`` (``LazyTensorStorage`` + round-robin writer).

    Args:
        directory: where the chunk files go (the job's ``ckpt/``).
        buffer: the buffer to save, or to refill on :meth:`load` (then empty).

    Examples:
        >>> import tempfile
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage
        >>> d = tempfile.mkdtemp()
        >>> rb = ReplayBuffer(storage=LazyTensorStorage(4), batch_size=2)
        >>> _ = rb.extend(TensorDict({"x": torch.arange(6.0)}, [6]))  # wraps: slots hold 4, 5, 2, 3
        >>> manifest = BufferCheckpoint(d, rb).save()
        >>> again = ReplayBuffer(storage=LazyTensorStorage(4), batch_size=2)
        >>> BufferCheckpoint(d, again).load(manifest)
        >>> again.storage[:4]["x"].tolist(), len(again)
        ([4.0, 5.0, 2.0, 3.0], 4)
    """

    def __init__(self, directory: str | Path, buffer: ReplayBuffer):
        self.dir = Path(directory)
        self.buffer = buffer
        self.chunks: list[dict] = []  # live chunks, in write order: {"file", "start", "n"}
        self.saved = 0  # write count the chunks cover
        self._obsolete: list[dict] = []

    @property
    def _size(self) -> int:
        return int(self.buffer.storage.max_size)

    def _write_count(self) -> int:
        return int(self.buffer.write_count)

    def save(self) -> dict:
        """Writes the transitions added since the last save; returns the manifest to keep."""
        count, size = self._write_count(), self._size
        if count > self.saved:
            first = max(self.saved, count - size)  # older ones are overwritten already
            index = torch.arange(first, count) % size
            self.dir.mkdir(parents=True, exist_ok=True)
            name = f"buffer_{first}_{count}.pt"
            tmp = self.dir / (name + ".tmp")
            torch.save(self.buffer.storage[index].clone(), tmp)
            with open(tmp, "rb") as f:
                os.fsync(f.fileno())
            os.replace(tmp, self.dir / name)
            self.chunks.append({"file": name, "start": first, "n": count - first})
            self.saved = count
        live = [c for c in self.chunks if c["start"] + c["n"] + size > count]  # a slot not yet overwritten
        self._obsolete += [c for c in self.chunks if c not in live]
        self.chunks = live
        return {"chunks": [dict(c) for c in live], "writer": self.buffer.writer.state_dict(), "write_count": count,
                "max_size": size}

    def prune(self) -> None:
        """Deletes the chunk files no manifest needs any more (call once the checkpoint is written)."""
        for c in self._obsolete:
            (self.dir / c["file"]).unlink(missing_ok=True)
        self._obsolete = []

    def load(self, manifest: dict) -> None:
        """Refills the (empty) buffer: every live chunk into its slots, then the writer's state."""
        if len(self.buffer):
            raise ValueError("BufferCheckpoint.load needs an empty buffer")
        size = self._size
        if manifest["max_size"] != size:
            raise ValueError(f"the checkpoint's buffer holds {manifest['max_size']} slots, this one {size}")
        for c in manifest["chunks"]:
            path = self.dir / c["file"]
            if not path.is_file():
                raise ValueError(f"checkpoint incomplete: replay chunk {path} is missing")
            index = torch.arange(c["start"], c["start"] + c["n"]) % size
            self.buffer.storage.set(index, torch.load(path, weights_only=False))
        self.buffer.writer.load_state_dict(manifest["writer"])
        count = int(manifest["write_count"])
        if len(self.buffer) != min(count, size) or self.buffer.write_count != count:
            raise RuntimeError(f"replay buffer refilled to {len(self.buffer)} transitions and write count "
                               f"{self.buffer.write_count}, expected {min(count, size)} and {count}: torchrl's "
                               f"storage or writer no longer behaves as this module assumes")
        self.chunks = [dict(c) for c in manifest["chunks"]]
        self.saved = int(manifest["write_count"])
        keep = {c["file"] for c in self.chunks}
        for stale in self.dir.glob("buffer_*.pt*"):  # written after the checkpoint by a job that was killed
            if stale.name not in keep:
                stale.unlink()
