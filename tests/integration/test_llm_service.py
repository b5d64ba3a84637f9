"""The embedded LLM server as a real process with the real models, through the gateway."""

import concurrent.futures
import json
import time

import httpx
import numpy as np
import pytest

from tests.conftest import TEST_KEY
from tests.support.timing import deadline_s

pytestmark = [pytest.mark.integration, pytest.mark.slow]
AUTH = {"Authorization": f"Bearer {TEST_KEY}"}


def _complete(base: str, **body: object) -> httpx.Response:
    return httpx.post(
        f"{base}/v1/llm/v1/completions", json=body, headers=AUTH, timeout=deadline_s(120)
    )


def test_n_samples_are_distinct_and_counted(gateway_url: str) -> None:
    response = _complete(
        gateway_url, prompt="The robot picked up the", n=8, max_tokens=12, temperature=1.0
    )
    assert response.status_code == 200
    body = response.json()
    texts = [c["text"] for c in body["choices"]]
    assert [c["index"] for c in body["choices"]] == list(range(8))
    assert len(set(texts)) == 8
    assert body["usage"]["completion_tokens"] > 8
    assert (
        body["usage"]["total_tokens"]
        == body["usage"]["prompt_tokens"] + body["usage"]["completion_tokens"]
    )


def test_prompt_list_times_n_indexes_like_openai(gateway_url: str) -> None:
    body = _complete(gateway_url, prompt=["Red", "Blue"], n=2, max_tokens=3, seed=1).json()
    assert [c["index"] for c in body["choices"]] == [0, 1, 2, 3]


def test_greedy_batched_equals_greedy_alone(gateway_url: str) -> None:
    # Shared prefill and left padding must not change what a prompt decodes to.
    prompts = ["A cup is on the table and the robot", "Hello"]
    together = _complete(gateway_url, prompt=prompts, max_tokens=8, temperature=0).json()
    alone = [_complete(gateway_url, prompt=p, max_tokens=8, temperature=0).json() for p in prompts]
    assert [c["text"] for c in together["choices"]] == [a["choices"][0]["text"] for a in alone]


def test_concurrent_seeded_requests_are_not_mixed_up(gateway_url: str) -> None:
    requests = [dict(prompt=f"Item {i}:", n=3, max_tokens=8, seed=100 + i) for i in range(4)]
    sequential = [_complete(gateway_url, **r).json()["choices"] for r in requests]
    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        parallel = list(pool.map(lambda r: _complete(gateway_url, **r).json()["choices"], requests))
    assert [[c["text"] for c in s] for s in sequential] == [
        [c["text"] for c in p] for p in parallel
    ]


def test_stop_strings_and_logprobs(gateway_url: str) -> None:
    body = _complete(
        gateway_url, prompt="1, 2, 3, 4,", max_tokens=20, temperature=0, stop=[", 7"], logprobs=2
    ).json()
    choice = body["choices"][0]
    assert ", 7" not in choice["text"] and choice["finish_reason"] == "stop"
    lp = choice["logprobs"]
    assert "".join(lp["tokens"]) == choice["text"]
    assert len(lp["token_logprobs"]) == len(lp["tokens"]) == len(lp["text_offset"])
    assert all(v <= 0 for v in lp["token_logprobs"])
    assert all(len(top) <= 2 for top in lp["top_logprobs"])


def test_chat_and_embeddings(gateway_url: str) -> None:
    chat = httpx.post(
        f"{gateway_url}/v1/llm/v1/chat/completions",
        headers=AUTH,
        timeout=deadline_s(60),
        json={
            "messages": [{"role": "user", "content": "Say yes."}],
            "max_tokens": 5,
            "n": 2,
            "logprobs": True,
            "top_logprobs": 1,
        },
    ).json()
    assert len(chat["choices"]) == 2
    assert chat["choices"][0]["message"]["role"] == "assistant"
    assert chat["choices"][0]["logprobs"]["content"]
    emb = httpx.post(
        f"{gateway_url}/v1/llm/v1/embeddings",
        headers=AUTH,
        json={"input": ["pick up the red block", "grab the red cube", "heat the soup"]},
    ).json()
    vectors = np.array([d["embedding"] for d in emb["data"]])
    assert vectors.shape == (3, 384)
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, atol=1e-4)
    sims = vectors @ vectors.T
    assert sims[0, 1] > sims[0, 2]
    url = f"{gateway_url}/v1/llm/v1/embeddings"
    same = httpx.post(url, headers=AUTH, json={"input": "a", "dimensions": 384})
    assert same.status_code == 200 and len(same.json()["data"][0]["embedding"]) == 384
    shorter = httpx.post(url, headers=AUTH, json={"input": "a", "dimensions": 256})
    assert shorter.status_code == 422
    assert shorter.json()["errors"][0]["field"] == "body.dimensions"


def test_one_model_by_id(gateway_url: str) -> None:
    base = f"{gateway_url}/v1/llm/v1/models"
    listed = httpx.get(base, headers=AUTH).json()["data"]
    for card in listed:
        one = httpx.get(f"{base}/{card['id']}", headers=AUTH)
        assert one.status_code == 200 and one.json() == card
    missing = httpx.get(f"{base}/no-such-model", headers=AUTH)
    assert missing.status_code == 404 and "served" in missing.json()["detail"]


def test_the_adapted_clara_planner_is_served_beside_its_base(gateway_url: str) -> None:
    listed = httpx.get(f"{gateway_url}/v1/llm/v1/models", headers=AUTH).json()["data"]
    cards = {card["id"]: card for card in listed}
    base = next(c["id"] for c in listed if c["kind"] == "completion" and c["parent"] is None)
    assert cards["clara-planner"]["kind"] == "completion"
    assert cards["clara-planner"]["parent"] == base
    prompt = "task: put the red block in the bowl\nrobot action: robot."
    first: dict[str, dict[str, float]] = {}
    for model in (base, "clara-planner"):
        response = _complete(gateway_url, model=model, prompt=prompt, max_tokens=3, logprobs=3)
        assert response.status_code == 200, response.text
        assert response.json()["model"] == model
        first[model] = response.json()["choices"][0]["logprobs"]["top_logprobs"][0]
    assert first[base] != first["clara-planner"]  # the adapter's weights are in use


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"prompt": "x", "n": 0}, "body.n"),
        ({"prompt": "x", "max_tokens": 25}, "body.max_tokens"),  # over this server's cap (24)
        ({"prompt": "x", "n": 17}, "body.n"),
        ({"prompt": "x", "temperature": 3}, "body.temperature"),
        ({"prompt": [], "n": 1}, "body.prompt"),
        ({"prompt": "x", "stop": ["a", "b", "c", "d", "e"]}, "body.stop"),
        ({"prompt": "x", "model": "gpt-9"}, "body.model"),
        ({"n": 1}, "body.prompt"),
    ],
)
def test_bad_input_names_the_field(gateway_url: str, body: dict[str, object], field: str) -> None:
    response = _complete(gateway_url, **body)
    assert response.status_code in (404, 422)
    assert response.headers["content-type"] == "application/problem+json"
    assert any(e["field"].startswith(field) for e in response.json()["errors"])


def test_prompt_longer_than_the_context_is_422(gateway_url: str) -> None:
    response = _complete(gateway_url, prompt="1 " * 16000, max_tokens=4)
    assert response.status_code == 422
    assert response.json()["errors"][0]["field"] == "body.prompt"


def _cancelled(llm_url: str) -> float:
    for line in httpx.get(f"{llm_url}/metrics").text.splitlines():
        if line.startswith("llm_generations_cancelled_total "):
            return float(line.split()[1])
    return 0.0


def test_an_abandoned_request_stops_generating(llm_url: str) -> None:
    # With one generation at a time, a request whose client gave up must not keep the model
    # busy in front of live requests: it is stopped, and counted.
    before = _cancelled(llm_url)
    try:
        httpx.post(
            f"{llm_url}/v1/completions",
            timeout=0.3,
            json={"prompt": ["word " * 300] * 4, "n": 16, "max_tokens": 24, "temperature": 1.0},
        )
    except httpx.TimeoutException:
        pass
    response = httpx.post(
        f"{llm_url}/v1/completions", timeout=deadline_s(60), json={"prompt": "Hi", "max_tokens": 2}
    )
    assert response.status_code == 200
    assert _cancelled(llm_url) == before + 1


def _events(response: httpx.Response) -> list[dict]:
    assert response.headers["content-type"].startswith("text/event-stream")
    lines = [line for line in response.text.splitlines() if line.startswith("data: ")]
    assert lines[-1] == "data: [DONE]"
    return [json.loads(line.removeprefix("data: ")) for line in lines[:-1]]


def test_a_completion_streams_as_server_sent_events(gateway_url: str) -> None:
    body = {"prompt": "1, 2, 3,", "max_tokens": 12, "temperature": 0, "n": 2, "stop": [", 8"]}
    whole = _complete(gateway_url, **body).json()
    streamed = httpx.post(
        f"{gateway_url}/v1/llm/v1/completions",
        headers=AUTH,
        timeout=deadline_s(120),
        json={**body, "stream": True},
    )
    chunks = _events(streamed)
    assert {c["object"] for c in chunks} == {"text_completion"}
    for choice in whole["choices"]:
        mine = [c["choices"][0] for c in chunks if c["choices"][0]["index"] == choice["index"]]
        # The deltas add up to the text the non-streamed call returns (greedy: the same
        # tokens), and the last one says why it ended.
        assert "".join(c["text"] for c in mine) == choice["text"]
        assert mine[-1]["finish_reason"] == choice["finish_reason"]
        assert all(c["finish_reason"] is None for c in mine[:-1])


def test_a_chat_reply_streams_as_chunks(gateway_url: str) -> None:
    body = {"messages": [{"role": "user", "content": "Count to five."}], "max_tokens": 10}
    whole = httpx.post(
        f"{gateway_url}/v1/llm/v1/chat/completions",
        headers=AUTH,
        timeout=deadline_s(120),
        json={**body, "temperature": 0},
    ).json()
    streamed = httpx.post(
        f"{gateway_url}/v1/llm/v1/chat/completions",
        headers=AUTH,
        timeout=deadline_s(120),
        json={**body, "temperature": 0, "stream": True},
    )
    chunks = _events(streamed)
    assert {c["object"] for c in chunks} == {"chat.completion.chunk"}
    deltas = [c["choices"][0]["delta"] for c in chunks]
    assert deltas[0]["role"] == "assistant"
    text = "".join(d.get("content", "") for d in deltas)
    assert text == whole["choices"][0]["message"]["content"]
    assert chunks[-1]["choices"][0]["finish_reason"] in ("stop", "length")
    with_logprobs = httpx.post(
        f"{gateway_url}/v1/llm/v1/chat/completions",
        headers=AUTH,
        json={**body, "stream": True, "logprobs": True},
    )
    assert with_logprobs.status_code == 422


def test_a_stream_abandoned_midway_stops_generating(llm_url: str) -> None:
    before = _cancelled(llm_url)
    body = {"prompt": ["word " * 200] * 4, "n": 16, "max_tokens": 24, "stream": True}
    with httpx.stream(
        "POST", f"{llm_url}/v1/completions", json=body, timeout=deadline_s(120)
    ) as response:
        assert response.status_code == 200
        next(response.iter_lines())  # the first event arrived: it is generating; hang up
    deadline = time.monotonic() + deadline_s(60)
    while _cancelled(llm_url) < before + 1 and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _cancelled(llm_url) == before + 1


def test_a_prompt_of_token_ids_completes_as_its_text(gateway_url: str) -> None:
    text = "1, 2, 3,"
    by_text = _complete(gateway_url, prompt=text, max_tokens=6, temperature=0).json()
    ids = by_text["usage"]["prompt_tokens"]
    # The same text's ids, from the served model's own tokenizer files.
    from transformers import AutoTokenizer

    from shared.llm_weights import cached_checkpoint, packaged_gguf
    from shared.settings.llm import LLMServerSettings

    settings = LLMServerSettings()
    tokenizer = AutoTokenizer.from_pretrained(
        cached_checkpoint(packaged_gguf(), settings.cache_dir)
    )
    encoded = tokenizer(text)["input_ids"]
    assert len(encoded) == ids
    by_ids = _complete(gateway_url, prompt=encoded, max_tokens=6, temperature=0).json()
    assert by_ids["choices"][0]["text"] == by_text["choices"][0]["text"]
    two = _complete(gateway_url, prompt=[encoded, encoded], max_tokens=2, temperature=0).json()
    assert len(two["choices"]) == 2
    unknown = _complete(gateway_url, prompt=[10**9], max_tokens=2)
    assert unknown.status_code == 422 and unknown.json()["errors"][0]["field"] == "body.prompt"
