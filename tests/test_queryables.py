"""The engine's queryables and client count over real zenoh sessions (two peers on loopback):
answers at a bounded rate, BUSY replies beyond it, a client that asks again gets its answer, and no
Python of ours runs on zenoh's threads (they run below the servo thread's priority)."""

from __future__ import annotations

import threading
import time

import pytest
import zenoh

from wbosc.behaviors.live import protocol
from wbosc.behaviors.live.clients import MAX_TRACKED_CLIENTS, LiveClients
from wbosc.behaviors.live.queryables import RateLimitedQueryable
from wbosc.behaviors.live.zenoh_session import endpoint, free_port, make_config
from wbosc.gui.engine_link import EngineLink, wait_for

KEY = "wbosc/v1/test-queryables/scene"
ANSWER = b"s" * 200_000
RATE = 5.0


@pytest.fixture()
def peers():
    port = free_port()
    engine = zenoh.open(make_config([endpoint(port)], []))
    client = zenoh.open(make_config([endpoint(0)], [endpoint(port)]))
    yield engine, client, port
    client.close()
    engine.close()


def _served(engine: zenoh.Session, client: zenoh.Session, threads: list[str]) -> RateLimitedQueryable:
    def answer() -> bytes:
        threads.append(threading.current_thread().name)
        return ANSWER
    queryable = RateLimitedQueryable(engine, KEY, answer, RATE)
    assert wait_for(lambda: any(r.ok is not None for r in client.get(KEY, timeout=2.0)), 10.0)
    return queryable


def test_a_flood_of_queries_gets_at_most_rate_answers_and_busy_replies_for_the_rest(peers) -> None:
    engine, client, _ = peers
    threads: list[str] = []
    queryable = _served(engine, client, threads)
    time.sleep(1.0)  # the bucket refills after the fixture's answer
    before = queryable.counts()
    replies: list[zenoh.Reply] = []
    ended = [0]  # queries zenoh has finished (answered, told busy, or dropped from the full ring)
    lock = threading.Lock()

    def on_reply(reply: zenoh.Reply) -> None:
        with lock:
            replies.append(reply)

    def on_end() -> None:
        with lock:
            ended[0] += 1
    start = time.monotonic()
    for _ in range(300):
        client.get(KEY, zenoh.handlers.Callback(on_reply, on_end), timeout=5.0)
        time.sleep(0.002)
    sent_for = time.monotonic() - start
    assert wait_for(lambda: ended[0] == 300, 10.0), ended
    with lock:
        answers = [r for r in replies if r.ok is not None]
        busy = [r for r in replies if r.ok is None]
    after = queryable.counts()
    assert all(r.ok.payload.to_bytes() == ANSWER for r in answers)
    # a full bucket of RATE answers, plus RATE a second while the flood lasted (+1 for the clock)
    assert 1 <= len(answers) <= RATE + RATE * (sent_for + 0.5) + 1, (len(answers), sent_for)
    assert len(answers) == after["answered"] - before["answered"]
    # every other query was told to ask again, unless the full ring dropped it (a loaded machine)
    assert len(busy) == after["busy"] - before["busy"] and len(busy) >= 1
    print(f"{len(answers)} answers, {len(busy)} busy, {300 - len(replies)} dropped in {sent_for:.2f} s")
    for reply in busy:
        payload = reply.err.payload.to_bytes()
        assert protocol.retry_after(payload) == pytest.approx(1.0 / RATE)
        assert "at most 5 times a second" in protocol.decode(payload)["busy"]
    # the answer was built on the queryable's own thread every time, never on one of zenoh's
    assert set(threads) == {"wbosc-query-scene"}, set(threads)
    queryable.close()


def test_a_client_told_busy_asks_again_and_gets_the_answer(peers) -> None:
    engine, client, port = peers
    queryable = _served(engine, client, [])
    link = EngineLink([endpoint(0)], [endpoint(port)], "test-queryables")
    try:
        assert wait_for(lambda: any(True for _ in link.session.get(KEY, timeout=2.0)), 10.0)  # found it
        for _ in range(int(RATE) + 2):  # empty the bucket
            list(client.get(KEY, timeout=2.0))
        assert queryable.counts()["busy"] >= 1
        start = time.monotonic()
        assert link.query(KEY, timeout=5.0) == ANSWER
        assert time.monotonic() - start < 2.0 / RATE + 1.0
    finally:
        link.close()
    queryable.close()


def test_a_client_kept_busy_gives_up_at_its_timeout_or_when_stopped(peers) -> None:
    engine, client, port = peers
    queryable = RateLimitedQueryable(engine, KEY, lambda: ANSWER, 1.0)  # one answer a second
    link = EngineLink([endpoint(0)], [endpoint(port)], "test-queryables")
    try:
        def answered() -> bool:
            try:
                return link.query(KEY, timeout=10.0) == ANSWER
            except TimeoutError:  # no reply: the link has not found the queryable yet
                return False
        assert wait_for(answered, 10.0)  # the bucket's one token taken: empty for a second now
        stopped = threading.Event()
        stopped.set()
        start = time.monotonic()
        with pytest.raises(TimeoutError, match="stopped while the engine was busy"):
            link.query(KEY, timeout=30.0, stop=stopped)
        with pytest.raises(TimeoutError, match="stayed busy for 0.5 s"):
            link.query(KEY, timeout=0.5)  # BUSY asks to wait 1 s: more than the timeout
        assert time.monotonic() - start < 0.9
        assert queryable.counts()["busy"] >= 2
    finally:
        link.close()
    queryable.close()


def test_a_query_that_nobody_answers_fails_with_a_timeout_naming_the_key(peers) -> None:
    _, _, port = peers
    link = EngineLink([endpoint(0)], [endpoint(port)], "test-queryables")
    try:
        start = time.monotonic()
        with pytest.raises(TimeoutError, match="no reply on .*/nothing within 0.5 s"):
            link.query("wbosc/v1/test-queryables/nothing", timeout=0.5)
        assert time.monotonic() - start < 1.5
    finally:
        link.close()


def test_an_error_the_engine_replies_is_raised_as_its_error_not_as_a_timeout(peers) -> None:
    engine, _, port = peers
    queryable = engine.declare_queryable(KEY, lambda query: query.reply_err(b'{"error": "no scene yet"}'))
    link = EngineLink([endpoint(0)], [endpoint(port)], "test-queryables")
    try:
        def raised() -> bool:
            try:
                link.query(KEY, timeout=2.0)
            except TimeoutError:  # no reply: the link has not found the queryable yet
                return False
            except ValueError as exc:
                return "the engine replied with an error" in str(exc) and "no scene yet" in str(exc)
            return False
        assert wait_for(raised, 10.0)
    finally:
        link.close()
        queryable.undeclare()


def test_client_tokens_are_counted_up_to_the_cap_and_forgotten_when_they_go(peers) -> None:
    engine, client, _ = peers
    clients = LiveClients(engine, "wbosc/v1/test-queryables/alive/client/*")
    tokens = [client.liveliness().declare_token(f"wbosc/v1/test-queryables/alive/client/c{n}") for n in range(3)]
    assert wait_for(lambda: len(clients) == 3, 10.0), len(clients)
    tokens.pop().undeclare()
    assert wait_for(lambda: len(clients) == 2, 10.0), len(clients)
    for n in range(MAX_TRACKED_CLIENTS + 5):
        clients.apply(f"extra{n}", True)
    assert len(clients) == MAX_TRACKED_CLIENTS
    clients.close()
