"""Which topics ``ros2 bag record`` takes, by rosbag2's rules (jazzy,
rosbag2_transport/topic_filter.cpp): named topics (``--topics``), topics of named types
(``--topic-types``) or every topic (``--all-topics``), or those matching ``--regex``;
then minus ``--exclude-topic-types``, ``--exclude-topics`` and ``--exclude-regex``;
hidden topics (a name token starting with ``_``, as ``/expert/_action/feedback``) only
with ``--include-hidden-topics``. A service's event topic (``<service>/_service_event``,
of type ``pkg/srv/Name_Event``, published where the service's introspection is on) is
taken by the service rules instead: ``--services``, ``--all-services`` or ``--regex`` on
the service name, minus ``--exclude-services`` and ``--exclude-regex``."""
from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field

SERVICE_EVENT = "/_service_event"   # rcl's service introspection topic postfix


def is_hidden(name: str) -> bool:
    """rclpy's topic_or_service_is_hidden: any token of the name starts with '_'."""
    return any(token.startswith("_") for token in name.split("/"))


def is_service_event(name: str, types: Iterable[str]) -> bool:
    """rosbag2_cpp's is_service_event_topic: the postfix and a srv/..._Event type."""
    return name.endswith(SERVICE_EVENT) and any("/srv/" in t and t.endswith("_Event")
                                                 for t in types)


@dataclass(frozen=True)
class TopicSelection:
    topics: frozenset[str] = frozenset()
    all_topics: bool = False
    regex: str = ""
    exclude_topics: frozenset[str] = field(default_factory=frozenset)
    exclude_regex: str = ""
    include_hidden: bool = False
    topic_types: frozenset[str] = field(default_factory=frozenset)
    exclude_topic_types: frozenset[str] = field(default_factory=frozenset)
    services: frozenset[str] = field(default_factory=frozenset)       # service names
    all_services: bool = False
    exclude_services: frozenset[str] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        for flag, pattern in (("--regex", self.regex), ("--exclude-regex", self.exclude_regex)):
            try:
                re.compile(pattern)
            except re.error as exc:
                raise ValueError(f"{flag} {pattern!r} is not a regular expression: {exc}") \
                    from exc

    def takes(self, name: str, types: Iterable[str] = ()) -> bool:
        """Whether the topic ``name`` (of ``types``, as the graph lists them) is taken."""
        types = list(types)
        if is_service_event(name, types):
            return self._takes_service(name[:-len(SERVICE_EVENT)])
        if not (self.all_topics or name in self.topics
                or any(t in self.topic_types for t in types)
                or (self.regex and re.search(self.regex, name))):
            return False
        if any(t in self.exclude_topic_types for t in types):
            return False
        if name in self.exclude_topics:
            return False
        if self.exclude_regex and re.search(self.exclude_regex, name):
            return False
        return self.include_hidden or not is_hidden(name)

    def _takes_service(self, service: str) -> bool:
        if not (self.all_services or service in self.services
                or (self.regex and re.search(self.regex, service))):
            return False
        if service in self.exclude_services:
            return False
        return not (self.exclude_regex and re.search(self.exclude_regex, service))
