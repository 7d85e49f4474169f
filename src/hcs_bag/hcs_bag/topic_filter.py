"""Which topics the recorder / player take (ROS-free)."""
from __future__ import annotations

import re


class TopicFilter:
    """``include`` / ``exclude`` regular expressions (full match against the topic name).

    Empty include = everything; empty exclude = nothing excluded. Raises ValueError
    naming the parameter for an invalid expression."""

    def __init__(self, include: str = '.*', exclude: str = ''):
        try:
            self._inc = re.compile(include or '.*')
        except re.error as exc:
            raise ValueError(f'parameter include: invalid regular expression {include!r}: {exc}') from None
        try:
            self._exc = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise ValueError(f'parameter exclude: invalid regular expression {exclude!r}: {exc}') from None

    def __call__(self, topic: str) -> bool:
        if not self._inc.fullmatch(topic):
            return False
        return not (self._exc and self._exc.fullmatch(topic))
