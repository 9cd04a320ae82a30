"""service_call.OnDemandClient: one client while calls use it, none otherwise."""
from __future__ import annotations

import threading

import pytest

from tail_ilc_common.service_call import OnDemandClient


class FakeNode:
    """What OnDemandClient needs of a node: create_client and destroy_client."""

    def __init__(self):
        self.created, self.destroyed, self.alive = [], [], set()

    def resolve_service_name(self, name):
        if not name or " " in name:
            raise RuntimeError("failed to resolve name: invalid")
        return "/" + name.lstrip("/")

    def create_client(self, srv_type, srv_name, **kwargs):
        client = object()
        self.created.append((srv_type, srv_name, kwargs))
        self.alive.add(client)
        return client

    def destroy_client(self, client):
        self.alive.remove(client)   # KeyError: destroyed twice or never made
        self.destroyed.append(client)


def test_calls_at_once_share_one_client_and_the_last_destroys_it():
    node = FakeNode()
    on_demand = OnDemandClient(node, "Srv", "/s", qos_profile="deep")
    inside, release = threading.Barrier(3), threading.Event()
    seen = []

    def call():
        with on_demand.client() as client:
            seen.append(client)
            inside.wait(10)
            release.wait(10)

    threads = [threading.Thread(target=call) for _ in range(2)]
    for t in threads:
        t.start()
    inside.wait(10)                        # both inside: one client, alive
    assert len(node.created) == 1 and seen[0] is seen[1] and node.alive == {seen[0]}
    assert on_demand.exists
    release.set()
    for t in threads:
        t.join(10)
    assert node.destroyed == [seen[0]] and not node.alive and not on_demand.exists
    assert node.created == [("Srv", "/s", {"qos_profile": "deep"})]


def test_each_call_after_the_last_one_ended_makes_a_new_client_even_when_it_raised():
    node = FakeNode()
    on_demand = OnDemandClient(node, "Srv", "/s")
    try:
        with on_demand.client():
            raise TimeoutError("no answer")
    except TimeoutError:
        pass
    assert len(node.destroyed) == 1 and not on_demand.exists
    with on_demand.client() as client:
        assert node.alive == {client}
    assert len(node.created) == 2 and not node.alive


def test_a_bad_service_name_is_refused_when_made_not_at_the_first_call():
    node = FakeNode()
    with pytest.raises(ValueError, match="service name 'bad name'"):
        OnDemandClient(node, "Srv", "bad name")
    assert not node.created
