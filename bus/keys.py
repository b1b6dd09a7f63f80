"""Key-expression matching with Zenoh's semantics, for the in-memory bus and for filters over recorded keys.

``*`` matches exactly one chunk, ``**`` zero or more chunks; any other chunk matches itself. Chunks starting with
``@`` are verbatim in Zenoh (never matched by wildcards); pushlab keys never use them.
"""

from __future__ import annotations

from functools import lru_cache


@lru_cache(maxsize=4096)
def key_matches(key_expr: str, key: str) -> bool:
    """True when the concrete ``key`` is matched by ``key_expr``."""
    return _match(tuple(key_expr.split("/")), tuple(key.split("/")))


def _match(pattern: tuple[str, ...], chunks: tuple[str, ...]) -> bool:
    if not pattern:
        return not chunks
    head = pattern[0]
    if head == "**":
        return any(_match(pattern[1:], chunks[i:]) for i in range(len(chunks) + 1)
                   if all(not c.startswith("@") for c in chunks[:i]))
    if not chunks:
        return False
    if head == "*":
        return not chunks[0].startswith("@") and _match(pattern[1:], chunks[1:])
    return head == chunks[0] and _match(pattern[1:], chunks[1:])
