"""How the CTranslate2 engine cuts a request's prompts into runs: prompts of similar length
decode together, far-apart lengths apart, the shared prefix goes in as a static prompt."""

from services.llm.engine.ct2_batching import MIN_STATIC, plan_runs

HEADER = list(range(1000, 1040))  # 40 tokens every prompt begins with


def _prompt(length: int, tag: int) -> list[int]:
    return HEADER + [tag] * (length - len(HEADER))


def test_every_prompt_lands_in_exactly_one_run() -> None:
    encoded = [_prompt(n, i) for i, n in enumerate([399, 335, 337, 340, 399, 211, 336, 339, 272])]
    runs = plan_runs(encoded, n=1, decode_steps=40, max_rows=64)
    assert sorted(p for r in runs for p in r.prompts) == list(range(len(encoded)))
    for run in runs:
        lengths = [len(encoded[p]) for p in run.prompts]
        assert lengths == sorted(lengths)
        assert max(lengths) - min(lengths) < 30  # no run steps through a long prompt tail


def test_close_lengths_share_a_run_and_its_header() -> None:
    encoded = [_prompt(n, i) for i, n in enumerate([300, 302, 305])]
    (run,) = plan_runs(encoded, n=1, decode_steps=40, max_rows=64)
    assert run.prompts == (0, 1, 2) and run.static == len(HEADER)


def test_samples_of_one_prompt_share_all_but_its_last_token() -> None:
    (run,) = plan_runs([_prompt(120, 7)], n=10, decode_steps=24, max_rows=64)
    assert run.static == 119


def test_a_run_holds_at_most_max_rows_rows() -> None:
    encoded = [_prompt(200, i) for i in range(6)]
    runs = plan_runs(encoded, n=4, decode_steps=16, max_rows=8)
    assert all(len(r.prompts) * 4 <= 8 for r in runs)
    assert plan_runs([_prompt(50, 1)], n=20, decode_steps=8, max_rows=8)[0].prompts == (0,)


def test_one_token_prompts_never_share_a_run_with_longer_ones() -> None:
    runs = plan_runs([[5], [6, 7, 8], [9]], n=1, decode_steps=4, max_rows=64)
    for run in runs:
        assert len({1 if p in (0, 2) else 3 for p in run.prompts}) == 1


def test_short_shared_prefixes_are_not_static() -> None:
    encoded = [[1, 2, 3] + [10 + i] * 50 for i in range(2)]
    (run,) = plan_runs(encoded, n=1, decode_steps=40, max_rows=64)
    assert run.static == 0 and MIN_STATIC > 3
