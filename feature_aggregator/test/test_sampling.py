"""StampedSampler: ticks depend on message stamps only, whatever the arrival order."""
import numpy as np
import pytest

from feature_aggregator.sampling import StampedSampler

S = 1_000_000_000


def stream_messages(n_streams=3, steps=35, dt=S // 10, start=5 * S):
    """Messages (stream, stamp, value) of streams publishing every dt; value = (stream, step)."""
    return [(s, start + k * dt, (s, k)) for k in range(steps) for s in range(n_streams)]


def run(messages, **kwargs):
    sampler = StampedSampler(n_streams=3, period_ns=S, latency_ns=S // 2, **kwargs)
    out = []
    for stream, stamp, value in messages:
        sampler.add(stream, stamp, value)
        out += sampler.take()
    return out


def test_ticks_hold_the_latest_message_at_or_before_each_tick():
    ticks = run(stream_messages())
    assert [t for t, _ in ticks] == [5 * S, 6 * S, 7 * S, 8 * S]
    assert ticks[1][1] == [(0, 10), (1, 10), (2, 10)]


def test_the_arrival_order_across_streams_does_not_change_the_samples():
    messages = stream_messages()
    want = run(messages)
    rng = np.random.default_rng(0)
    for _ in range(20):
        per_stream = [[m for m in messages if m[0] == s] for s in range(3)]
        shuffled = []
        while any(per_stream):  # interleave the streams randomly, each stream in its own order
            s = rng.choice([i for i, q in enumerate(per_stream) if q])
            shuffled.append(per_stream[s].pop(0))
        assert run(shuffled) == want


def test_the_first_tick_is_the_latest_first_stamp():
    sampler = StampedSampler(n_streams=2, period_ns=S, latency_ns=0)
    sampler.add(0, 3 * S, "a0")
    sampler.add(0, 4 * S, "a1")
    assert sampler.tick_ns is None
    sampler.add(1, 4 * S, "b0")
    assert sampler.tick_ns == 4 * S
    assert sampler.take() == [(4 * S, ["a1", "b0"])]


def test_a_silent_stream_delays_a_tick_until_the_latency_has_passed():
    sampler = StampedSampler(n_streams=2, period_ns=S, latency_ns=S // 2)
    sampler.add(0, 0, "a0")
    sampler.add(1, 0, "b0")
    assert sampler.take() == [(0, ["a0", "b0"])]
    sampler.add(0, S + 1, "a1")  # stream 1 has nothing after t = 0
    assert sampler.take(now_ns=S + S // 4) == []
    assert sampler.take(now_ns=S + S // 2) == [(S, ["a0", "b0"])]
    assert sampler.take(now_ns=10 * S) == []  # nothing is sampled beyond the data


def test_out_of_order_messages_are_dropped_and_counted():
    sampler = StampedSampler(n_streams=1, period_ns=S, latency_ns=0)
    sampler.add(0, 2 * S, "new")
    sampler.add(0, S, "old")
    assert sampler.out_of_order == 1
    assert sampler.take() == [(2 * S, ["new"])]


def test_reset_restarts_the_schedule_with_the_next_messages():
    sampler = StampedSampler(n_streams=1, period_ns=S, latency_ns=0)
    sampler.add(0, 0, "x")
    assert sampler.take() == [(0, ["x"])]
    sampler.reset()
    sampler.add(0, 7 * S + 3, "y")
    assert sampler.take() == [(7 * S + 3, ["y"])]


def test_reset_with_an_episode_start_drops_late_messages_of_the_previous_episode():
    sampler = StampedSampler(n_streams=2, period_ns=S, latency_ns=0)
    sampler.reset(start_ns=5 * S + 1)
    sampler.add(0, 5 * S, "late a")  # stamped before the start: from the previous episode
    sampler.add(1, 5 * S, "late b")
    assert sampler.tick_ns is None and sampler.take(now_ns=100 * S) == []
    sampler.add(0, 5 * S + 1, "a0")
    sampler.add(1, 5 * S + 1, "b0")
    assert sampler.take() == [(5 * S + 1, ["a0", "b0"])]


def test_reset_with_an_episode_start_keeps_ticks_on_its_grid():
    sampler = StampedSampler(n_streams=2, period_ns=S, latency_ns=0)
    sampler.reset(start_ns=S)
    sampler.add(0, S, "a0")
    sampler.add(1, S + S // 2, "b0")  # b missed the start: the first tick is the next one on the grid
    assert sampler.tick_ns == 2 * S
    sampler.add(0, 2 * S, "a1")
    sampler.add(1, 2 * S, "b1")
    assert sampler.take() == [(2 * S, ["a1", "b1"])]


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="period_ns"):
        StampedSampler(n_streams=1, period_ns=0, latency_ns=0)
