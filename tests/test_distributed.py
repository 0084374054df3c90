"""The scale-out demo (docs/scaling.md) end to end on loopback: two rollout worker processes, each
with its own envs and seed, feed one learner over TCP; the learner's update changes the weights it
broadcasts next."""
from skillblender.distributed import demo


def test_workers_feed_one_learner_on_loopback():
    out = demo("h1_reaching", workers=2, envs_per_worker=3, steps=5, rounds=2, log=lambda *_: None)
    assert sorted(out["workers"]) == [0, 1000]  # two distinct workers, distinct seeds
    assert [h["transitions"] for h in out["history"]] == [2 * 3 * 5] * 2
    assert all(h["steps_per_s"] > 0 for h in out["history"])
    assert out["weights_changed"]
