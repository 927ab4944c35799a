"""Progress bars on stderr (tqdm), silent when asked or when not needed."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from tqdm import tqdm


class _Bar:
    def __init__(self, bar: tqdm) -> None:
        self.bar = bar
        self._last = 0

    def callback(self, done: int, total: int) -> None:
        # Called every control step; only touch tqdm every 1% to keep the loop fast.
        if done - self._last >= max(1, total // 100) or done == total:
            self.bar.update(done - self._last)
            self._last = done

    def set_postfix(self, **kw) -> None:
        self.bar.set_postfix(**kw)

    def update(self, n: int = 1) -> None:
        self.bar.update(n)


@contextmanager
def progress_bar(total: int, desc: str, disable: bool = False) -> Iterator[_Bar]:
    bar = tqdm(total=total, desc=desc, disable=disable, leave=False, dynamic_ncols=True)
    try:
        yield _Bar(bar)
    finally:
        bar.close()
