"""The crash-safe file a flight log is written through: unbuffered, and it never raises."""

from __future__ import annotations

from pathlib import Path


class GuardedFile:
    """Unbuffered file the Rust writer writes through; swallows write errors and remembers the first.

    Unbuffered: every chunk the writer completes goes straight to the kernel, so a SIGKILL loses
    only the chunk still open. Swallowing (instead of raising into the SDK) means exactly one error
    message — ours — and no retry storm; the writer thread checks :attr:`error` after every
    operation and stops.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.error: OSError | None = None
        self.bytes_written = 0
        self._f = open(path, "wb", buffering=0)  # noqa: SIM115 - closed by close()

    def write(self, data: bytes | bytearray) -> int:
        """Write all of ``data`` (looping over short writes); after an error, count nothing."""
        if self.error is None:
            try:
                view = memoryview(data)
                while view:
                    n = self._f.write(view)
                    if n is None or n <= 0:
                        raise OSError(f"short write to {self.path}")
                    view = view[n:]
                self.bytes_written += len(data)
            except OSError as e:
                self.error = e
        return len(data)

    def seek(self, offset: int, whence: int = 0) -> int:
        """Seek; on an error remember it and report the current end."""
        try:
            return self._f.seek(offset, whence)
        except OSError as e:
            if self.error is None:
                self.error = e
            return self.bytes_written

    def flush(self) -> None:
        """Nothing to do: unbuffered, every write already reached the kernel."""

    def close(self) -> None:
        """Close; an error is remembered, not raised."""
        try:
            self._f.close()
        except OSError as e:
            if self.error is None:
                self.error = e
