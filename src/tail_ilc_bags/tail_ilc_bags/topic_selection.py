"""Which topics ``ros2 bag record`` takes, by rosbag2's rules (jazzy,
rosbag2_transport/topic_filter.cpp): named topics (``--topics``) or every topic
(``--all``), or those matching ``--regex``; then minus ``--exclude-topics`` and
``--exclude-regex``; hidden topics (a name token starting with ``_``, as
``/expert/_action/feedback``) only with ``--include-hidden-topics``."""
from __future__ import annotations

import re
from dataclasses import dataclass, field


def is_hidden(name: str) -> bool:
    """rclpy's topic_or_service_is_hidden: any token of the name starts with '_'."""
    return any(token.startswith("_") for token in name.split("/"))


@dataclass(frozen=True)
class TopicSelection:
    topics: frozenset[str] = frozenset()
    all_topics: bool = False
    regex: str = ""
    exclude_topics: frozenset[str] = field(default_factory=frozenset)
    exclude_regex: str = ""
    include_hidden: bool = False

    def __post_init__(self) -> None:
        for flag, pattern in (("--regex", self.regex), ("--exclude-regex", self.exclude_regex)):
            try:
                re.compile(pattern)
            except re.error as exc:
                raise ValueError(f"{flag} {pattern!r} is not a regular expression: {exc}") \
                    from exc

    def takes(self, name: str) -> bool:
        if not (self.all_topics or name in self.topics
                or (self.regex and re.search(self.regex, name))):
            return False
        if name in self.exclude_topics:
            return False
        if self.exclude_regex and re.search(self.exclude_regex, name):
            return False
        return self.include_hidden or not is_hidden(name)
