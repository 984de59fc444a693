"""Who is asking: the operator (every route), an observer (reads only: the page, the status, the stream), or
nobody. A request says it with ``?token=`` (scripts, API clients, the first load of the page) or with the cookie
that the first load sets, which keeps the token out of the address bar, the browser's history and screenshots.

Tokens are compared as bytes: :func:`secrets.compare_digest` raises on a ``str`` that is not ASCII, which made a
500 of any such token.
"""

from __future__ import annotations

import hashlib
import re
import secrets
from collections.abc import Mapping

from cogait.errors import ConfigError

OPERATOR, OBSERVER = "operator", "observer"
#: longer than any token this server makes or takes: a longer candidate is refused without comparing
MAX_TOKEN_BYTES = 256
_TOKEN = re.compile(r"[A-Za-z0-9_-]{1,256}")  # URL-safe and cookie-safe as it stands


class Access:
    """The operator's token and, when given, an observer's; each role's cookie name."""

    def __init__(self, operator: str, observer: str | None = None):
        tokens = {OPERATOR: operator} if observer is None else {OPERATOR: operator, OBSERVER: observer}
        for role, token in tokens.items():
            if not isinstance(token, str) or not _TOKEN.fullmatch(token):
                raise ConfigError(f"{role} token", token, "1 to 256 characters of A-Z, a-z, 0-9, - and _")
        if observer is not None and secrets.compare_digest(operator.encode(), observer.encode()):
            raise ConfigError("observer token", "the operator's", "a token of its own")
        self._tokens = {role: token.encode() for role, token in tokens.items()}
        # cookies ignore the port: a name of the token's own keeps two sessions on one machine from overwriting
        # each other's, and lets a browser hold both links of one session
        self.cookie_names = {role: "cogait-" + hashlib.sha256(token).hexdigest()[:16]
                             for role, token in self._tokens.items()}

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(self._tokens)

    def token_role(self, candidate: str | None) -> str | None:
        """The role whose token ``candidate`` is, or None."""
        if candidate is None:
            return None
        try:
            raw = candidate.encode("utf-8")
        except UnicodeEncodeError:  # a lone surrogate: no token of ours
            return None
        if len(raw) > MAX_TOKEN_BYTES:
            return None
        found = None
        for role, token in self._tokens.items():  # every one compared, so the time says nothing of which matched
            if secrets.compare_digest(raw, token):
                found = role
        return found

    def role(self, query_token: str | None, cookies: Mapping[str, str]) -> str | None:
        """Who a request is: by its ``?token=`` when it has one (a wrong one is nobody, whatever the cookies say),
        else by its cookies, the operator's first (a browser that opened both links is its operator's)."""
        if query_token is not None:
            return self.token_role(query_token)
        for role in self.roles:
            value = cookies.get(self.cookie_names[role])
            if value is not None and self.token_role(value) == role:
                return role
        return None

    def cookie(self, role: str) -> tuple[str, str]:
        """The name and value of ``role``'s cookie."""
        return self.cookie_names[role], self._tokens[role].decode()
