"""``retained_heap``: glibc takes its settings for the block, and the heap's top is trimmed
again after it."""

from __future__ import annotations

import pytest

from seqlpd.slam import heap


def test_retained_heap_takes_its_settings_and_trims_after(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    libc = heap._glibc()
    if libc is None:
        pytest.skip("not glibc: retained_heap changes nothing here")
    calls: list[tuple[int, int]] = []
    real = libc.mallopt

    class Spy:
        def __getattr__(self, name: str) -> object:
            return getattr(libc, name)

        def mallopt(self, key: int, value: int) -> int:
            calls.append((key, value))
            return int(real(key, value))

    monkeypatch.setattr(heap, "_glibc", lambda: Spy())
    with heap.retained_heap() as took:
        assert took
        assert dict(calls) == heap._RETAINED
    assert dict(calls[len(heap._RETAINED):]) == heap._AFTER
    assert heap._AFTER[heap._M_TRIM_THRESHOLD] < heap._RETAINED[heap._M_TRIM_THRESHOLD]


def test_retained_heap_off_changes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse() -> None:
        raise AssertionError("retained_heap(False) must not reach the allocator")

    monkeypatch.setattr(heap, "_glibc", refuse)
    with heap.retained_heap(False) as took:
        assert took is False
