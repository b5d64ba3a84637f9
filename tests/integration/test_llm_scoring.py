"""Candidate scoring over HTTP, as the persona infuser and vLLM clients do it: `echo` with
`logprobs` and `max_tokens: 0` returns every prompt token's logprob, and a client sums those
past the shared prefix (`text_offset >= len(prefix)`)."""

import httpx
import pytest

from tests.support.timing import deadline_s

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _complete(llm_url: str, **body: object) -> httpx.Response:
    return httpx.post(f"{llm_url}/v1/completions", json=body, timeout=deadline_s(120))


def _candidate_logprob(logprobs: dict, prefix: str) -> float:
    return sum(
        lp
        for lp, offset in zip(logprobs["token_logprobs"], logprobs["text_offset"], strict=True)
        if offset >= len(prefix)
    )


def test_candidates_are_scored_and_the_right_one_ranks_first(llm_url: str) -> None:
    prefix = "The capital of France is"
    candidates = [" banana", " Paris", " a"]
    body = _complete(
        llm_url,
        prompt=[prefix + c for c in candidates],
        echo=True,
        logprobs=0,
        max_tokens=0,
    ).json()
    assert [c["index"] for c in body["choices"]] == [0, 1, 2]
    assert body["usage"]["completion_tokens"] == 0
    for choice, candidate in zip(body["choices"], candidates, strict=True):
        assert choice["text"] == prefix + candidate and choice["finish_reason"] == "length"
        lp = choice["logprobs"]
        assert "".join(lp["tokens"]) == choice["text"]
        assert len(lp["tokens"]) == len(lp["token_logprobs"]) == len(lp["text_offset"])
        pairs = list(zip(lp["tokens"], lp["text_offset"], strict=True))
        assert all(choice["text"][o : o + len(t)] == t for t, o in pairs)
        assert "".join(t for t, o in pairs if o >= len(prefix)) == candidate
        assert lp["token_logprobs"][0] is None and lp["top_logprobs"][0] is None
        assert all(v <= 0 for v in lp["token_logprobs"][1:])
    assert body["usage"]["prompt_tokens"] == sum(
        len(c["logprobs"]["tokens"]) for c in body["choices"]
    )
    scores = [_candidate_logprob(c["logprobs"], prefix) for c in body["choices"]]
    assert scores[1] > scores[0] + 2  # " Paris" over " banana"


def test_echo_with_generation_puts_the_prompt_in_front(llm_url: str) -> None:
    prompt = "1, 2, 3, 4,"
    plain = _complete(llm_url, prompt=prompt, max_tokens=6, temperature=0, logprobs=2).json()
    echoed = _complete(
        llm_url, prompt=prompt, max_tokens=6, temperature=0, logprobs=2, echo=True
    ).json()
    generated, both = plain["choices"][0], echoed["choices"][0]
    assert both["text"] == prompt + generated["text"]
    lp, gen_lp = both["logprobs"], generated["logprobs"]
    prompt_tokens = echoed["usage"]["prompt_tokens"]
    assert lp["tokens"][prompt_tokens:] == gen_lp["tokens"]
    assert lp["token_logprobs"][prompt_tokens:] == pytest.approx(gen_lp["token_logprobs"], abs=1e-3)
    assert lp["text_offset"][prompt_tokens:] == [len(prompt) + o for o in gen_lp["text_offset"]]
    assert all(len(alts) == 2 for alts in lp["top_logprobs"][1:])
    # Without logprobs, echo only repeats the prompt; token ids come back as their text.
    ids = _complete(llm_url, prompt=[16, 28, 17], echo=True, max_tokens=0).json()["choices"][0]
    assert ids["logprobs"] is None and ids["text"]


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"prompt": "x", "max_tokens": 0}, "body.max_tokens"),
        ({"prompt": "x", "echo": True, "stream": True}, "body.stream"),
        ({"prompt": "x", "echo": 1}, "body.echo"),
        ({"prompt": "x", "echo": True, "logprobs": 6, "max_tokens": 0}, "body.logprobs"),
        ({"prompt": "x", "echo": True, "max_tokens": -1}, "body.max_tokens"),
    ],
)
def test_bad_echo_requests_name_the_field(llm_url: str, body: dict, field: str) -> None:
    response = _complete(llm_url, **body)
    assert response.status_code == 422
    assert response.headers["content-type"] == "application/problem+json"
    assert [e["field"] for e in response.json()["errors"]] == [field]
