"""Application tokens: made once, shown once, stored only as their SHA-256.

A presented bearer token is hashed and compared against every stored hash with
:func:`hmac.compare_digest`, without stopping at the first match, so the time taken does not
depend on which (or whether any) application's hash matched.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from collections.abc import Iterable

from uavplan.service.config import AppEntry

TOKEN_BYTES = 32


def new_token() -> str:
    """A fresh random token (URL-safe text, 256 bits)."""
    return "uvp_" + secrets.token_urlsafe(TOKEN_BYTES)


def token_sha256(token: str) -> str:
    """The SHA-256 of a token, lowercase hex: what the config stores."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


class TokenBook:
    """The applications allowed in, looked up by their token."""

    def __init__(self, apps: Iterable[AppEntry]) -> None:
        self._apps = tuple(apps)
        self._digests = tuple(bytes.fromhex(a.token_sha256) for a in self._apps)

    @property
    def apps(self) -> tuple[AppEntry, ...]:
        """Every application, in config order."""
        return self._apps

    def lookup(self, token: str) -> AppEntry | None:
        """The application whose token this is, or None (constant time in the match)."""
        digest = hashlib.sha256(token.encode("utf-8")).digest()
        found: AppEntry | None = None
        for app, stored in zip(self._apps, self._digests, strict=True):
            if hmac.compare_digest(digest, stored):
                found = app
        return found
