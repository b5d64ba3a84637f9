"""The Redis store against a real Redis server."""

import asyncio
import uuid

import pytest

from shared.redis_store import RedisStore

pytestmark = pytest.mark.integration


@pytest.fixture
async def store(redis_url: str):  # type: ignore[no-untyped-def]
    store = RedisStore(redis_url, namespace=f"test-{uuid.uuid4().hex[:8]}")
    yield store
    keys = [k async for k in store.redis.scan_iter(f"{store.namespace}:*")]
    await store.delete(*keys)
    await store.close()


async def test_json_values_round_trip_and_expire(store: RedisStore) -> None:
    key = store.key("session", "a")
    await store.set_json(key, {"turns": [1, 2], "label": "clear"}, ttl_s=0.2)
    assert await store.get_json(key) == {"turns": [1, 2], "label": "clear"}
    await asyncio.sleep(0.35)
    assert await store.get_json(key) is None


async def test_rate_limit_allows_the_burst_then_refuses_with_a_wait(store: RedisStore) -> None:
    key = store.key("ratelimit", "k")
    decisions = [await store.rate_limit(key, rate_per_s=2, burst=3) for _ in range(5)]
    assert [d.allowed for d in decisions] == [True, True, True, False, False]
    assert 0 < decisions[3].retry_after_s <= 0.5 + 0.05
    await asyncio.sleep(decisions[3].retry_after_s + 0.05)
    assert (await store.rate_limit(key, rate_per_s=2, burst=3)).allowed


async def test_rate_limit_is_per_key(store: RedisStore) -> None:
    for _ in range(2):
        await store.rate_limit(store.key("ratelimit", "a"), rate_per_s=1, burst=1)
    assert (await store.rate_limit(store.key("ratelimit", "b"), rate_per_s=1, burst=1)).allowed
