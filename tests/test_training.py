"""Losses, tuple sampling, the schedule, checkpoints/resume and a tiny training run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from seqlpd.data.groundtruth import training_tuples  # noqa: E402
from seqlpd.errors import ConfigError  # noqa: E402
from seqlpd.training.config import AugmentConfig, parse_train_config  # noqa: E402
from seqlpd.training.losses import lazy_quadruplet_loss, lazy_triplet_loss  # noqa: E402
from seqlpd.training.trainer import augment, learning_rate, train, train_mode  # noqa: E402
from seqlpd.training.tuples import TupleSampler  # noqa: E402

TINY = {"architecture": "lpd_light", "model": {"output_dim": 16, "clusters": 4},
        "data": {"train_seeds": [0, 1], "val_seeds": [100, 101], "places": 12,
                 "num_points": 128},
        "negatives": 4, "epochs": 1, "steps_per_epoch": 2, "optim": {"lr": 1e-3},
        "device": "cpu", "progress": False}


def test_losses_by_hand() -> None:
    q = torch.tensor([[0.0, 0.0]])
    pos = torch.tensor([[[1.0, 0.0], [0.0, 2.0]]])          # squared distances 1 and 4
    neg = torch.tensor([[[1.2, 0.0], [3.0, 0.0]]])          # 1.44 and 9
    other = torch.tensor([[1.0, 0.0]])                       # to negatives: 0.04 and 4
    # closest: max(0.5 + 1 - 1.44, 0.5 + 1 - 9)_+ = 0.06; second: 0.2 + 1 - 0.04 = 1.16
    assert lazy_triplet_loss(q, pos, neg).item() == pytest.approx(0.06, abs=1e-6)
    assert lazy_quadruplet_loss(q, pos, neg, other).item() == pytest.approx(1.22, abs=1e-6)
    # farthest positive: 0.5 + 4 - 1.44 = 3.06
    assert lazy_triplet_loss(q, pos, neg, positive="farthest").item() == pytest.approx(3.06)
    far = neg * 10
    assert lazy_triplet_loss(q, pos, far).item() == 0.0


def test_sampler_respects_radii_and_mines_hard_negatives() -> None:
    pos = np.c_[np.arange(60) * 5.0, np.zeros(60)]
    t = training_tuples(pos, 10, 50)
    s = TupleSampler(t, positives=2, negatives=6, hard=3, seed=0)
    emb = np.c_[np.arange(60.0), np.zeros(60)]
    s.set_embeddings(emb)
    for q in (0, 30, 59):
        tup = s.sample(q)
        assert np.all(np.abs(pos[tup.positives, 0] - pos[q, 0]) <= 10)
        assert np.all(np.abs(pos[tup.negatives, 0] - pos[q, 0]) > 50)
        assert len(set(tup.negatives.tolist())) == 6
        assert abs(pos[tup.other, 0] - pos[q, 0]) > 50
        for n in tup.negatives:
            assert abs(pos[tup.other, 0] - pos[n, 0]) > 10
        d = np.abs(emb[t.negatives(q), 0] - q)
        assert set(np.abs(emb[tup.negatives[:3], 0] - q)) == set(np.sort(d)[:3])


def test_schedule_and_config_errors() -> None:
    cfg = parse_train_config({})
    assert learning_rate(cfg, 0) == 5e-5
    assert learning_rate(cfg, 5) == pytest.approx(4.5e-5)
    assert learning_rate(cfg, 200) == 1e-5
    with pytest.raises(ConfigError, match="held out"):
        parse_train_config({"data": {"train_seeds": [1, 2], "val_seeds": [2]}})
    with pytest.raises(ConfigError, match="negatves"):
        parse_train_config({"negatves": 3})


def test_tiny_run_checkpoints_and_resumes(tmp_path: Path) -> None:
    cfg = parse_train_config({**TINY, "out": str(tmp_path)})
    res = train(cfg)
    assert len(res.history) == 1 and np.isfinite(res.history[0]["loss"])
    assert "recall@1" in res.untrained and (tmp_path / "last.pt").is_file()
    more = parse_train_config({**TINY, "out": str(tmp_path), "epochs": 2})
    res2 = train(more, resume=True)
    assert [h["epoch"] for h in res2.history] == [0, 1]
    assert res2.untrained == res.untrained


def test_training_beats_untrained(tmp_path: Path) -> None:
    # About 10 s here: procedural toy worlds (the trainer's "toy" source), a reduced NetVLAD.
    cfg = parse_train_config({
        "architecture": "lpd_light", "model": {"output_dim": 32, "clusters": 8},
        "data": {"train_seeds": [0, 1, 2], "val_seeds": [100, 101], "places": 20,
                 "num_points": 256},
        "negatives": 6, "epochs": 3, "steps_per_epoch": 10,
        "optim": {"lr": 1e-3, "min_lr": 1e-4}, "device": "cpu", "progress": False,
        "out": str(tmp_path)})
    res = train(cfg)
    losses = [h["loss"] for h in res.history]
    assert losses[-1] < losses[0]
    assert res.history[-1]["recall@1"] > res.untrained["recall@1"]


def test_augment_turns_xyz_about_z_and_keeps_features() -> None:
    x = torch.randn(4, 50, 7)
    assert augment(x, AugmentConfig()) is x
    torch.manual_seed(3)
    y = augment(x, AugmentConfig(yaw=180.0))
    torch.testing.assert_close(y[..., 2:], x[..., 2:])            # z and features untouched
    torch.testing.assert_close(y[..., :2].norm(dim=-1), x[..., :2].norm(dim=-1))
    assert not torch.allclose(y[..., :2], x[..., :2])
    # One rigid turn per cloud: pairwise distances inside each cloud are kept.
    exact = "donot_use_mm_for_euclid_dist"
    torch.testing.assert_close(torch.cdist(y[..., :3], y[..., :3], compute_mode=exact),
                               torch.cdist(x[..., :3], x[..., :3], compute_mode=exact),
                               atol=1e-4, rtol=1e-4)
    torch.manual_seed(3)
    torch.testing.assert_close(augment(x, AugmentConfig(yaw=180.0)), y)   # seeded: repeats
    small = augment(x, AugmentConfig(yaw=5.0))
    cos = (small[..., :2] * x[..., :2]).sum(-1) / x[..., :2].norm(dim=-1) ** 2
    assert bool((cos > np.cos(np.radians(5.0)) - 1e-4).all())
    jittered = augment(x, AugmentConfig(jitter=0.01))
    assert 0 < float((jittered[..., :3] - x[..., :3]).abs().max()) < 0.1
    torch.testing.assert_close(jittered[..., 3:], x[..., 3:])


def test_freeze_bn_keeps_running_statistics_while_weights_learn(tmp_path: Path) -> None:
    from seqlpd.nn.checkpoint import build_model

    model = build_model("pointnetvlad", output_dim=16, clusters=4)
    train_mode(model, freeze_bn=True)
    bns = [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    assert bns and not any(m.training for m in bns) and model.training
    before = {k: v.clone() for k, v in model.state_dict().items() if "running" in k}
    weights = {n: p.detach().clone() for n, p in model.named_parameters()}
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    model(torch.randn(4, 64, 3)).sum().backward()
    opt.step()
    for k, v in model.state_dict().items():
        if k in before:
            torch.testing.assert_close(v, before[k])
    changed = [n for n, p in model.named_parameters() if not torch.equal(p, weights[n])]
    # The main layers learn (the T-Nets' inner layers get no gradient at their identity start).
    assert "mlp1.0.weight" in changed and len(changed) >= 20
    train_mode(model, freeze_bn=False)
    assert all(m.training for m in bns)
    # The option travels through the config and a tiny run completes with it.
    cfg = parse_train_config({**TINY, "architecture": "pointnetvlad", "freeze_bn": True,
                              "out": str(tmp_path), "validate_every": 0})
    assert cfg.freeze_bn and train(cfg).history[0]["steps"] == 2


def test_time_limit_stops_after_the_epoch(tmp_path: Path) -> None:
    cfg = parse_train_config({**TINY, "out": str(tmp_path), "epochs": 5, "time_limit_s": 1e-3,
                              "validate_every": 0})
    res = train(cfg)
    assert res.stopped_early and len(res.history) == 1
    assert res.history[0]["steps"] == 2 and res.history[0]["step_s"] > 0


@pytest.fixture(scope="module")
def sim_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One cache folder for the module's tests, so that the tiny drive is simulated once."""
    return tmp_path_factory.mktemp("sim-cache")


def test_sim_places_are_cut_once_and_cached(sim_cache: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    from seqlpd.training import data

    tmp_path = sim_cache
    monkeypatch.setenv("SEQLPD_CACHE", str(tmp_path))
    first = data.sim_places([1], frames=24, num_points=64, stride=2.0)
    assert first.clouds.shape[1:] == (64, 3) and len(first) >= 2
    assert set(first.run.tolist()) == {0, 1} and np.all(np.diff(first.run) >= 0)
    assert list(tmp_path.glob("*/submaps-n64-s2-seed1-*.npz"))

    def fail(*_: object, **__: object) -> None:
        raise AssertionError("submaps were cut again instead of read from the cache")

    monkeypatch.setattr("seqlpd.data.submaps.pointnetvlad_submaps", fail)
    again = data.sim_places([1], frames=24, num_points=64, stride=2.0)
    np.testing.assert_array_equal(again.clouds, first.clouds)
    np.testing.assert_array_equal(again.positions, first.positions)


def test_scan_places_are_the_descriptors_own_clouds(sim_cache: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """A scan training set holds, per place, exactly the cloud the learned descriptor
    prepares from that raw scan at run time, so the network trains on what it is fed."""
    from seqlpd.data.kitti import KittiOdometry
    from seqlpd.descriptors.learned import network_input
    from seqlpd.plugins.registry import build
    from seqlpd.sim import cached_sequence
    from seqlpd.training import data

    tmp_path = sim_cache
    monkeypatch.setenv("SEQLPD_CACHE", str(tmp_path))
    places = data.sim_places([1], frames=24, num_points=64, stride=3.0, unit="scan")
    assert places.clouds.shape[1:] == (64, 3) and len(places) >= 4
    assert set(places.run.tolist()) == {0, 1} and np.all(np.diff(places.run) >= 0)
    steps = np.linalg.norm(np.diff(places.positions, axis=0), axis=1)
    assert steps.min() >= 3.0 - 1e-6, "places must lie at least a stride apart"
    cache = list(tmp_path.glob("*/scans-n64-s3-*.npz"))
    assert len(cache) == 1
    picks = np.load(cache[0])["centre"]

    ds = KittiOdometry(path=str(cached_sequence(seed=1, frames=24, route="procedural")))
    d = build("descriptor", "lpd_light", weights=None, num_points=64, remove_ground=True,
              canonical_yaw=True, output_dim=16)
    for k in (0, len(picks) - 1):
        want = d.prepare(ds[int(picks[k])].points)
        got = network_input(places.clouds[k].astype(np.float64), d.features, canonical=True)
        np.testing.assert_allclose(got, want, atol=1e-5)

    with pytest.raises(Exception, match="unknown place unit 'scans'"):
        data.sim_places([1], frames=24, num_points=64, unit="scans")


def test_both_sensors_drive_one_world_in_one_place_frame(sim_cache: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """A world driven with two LiDARs gives each sensor's scans at the same places, in one
    world: a place seen by the other sensor is a positive, not a negative."""
    from seqlpd.training import data

    monkeypatch.setenv("SEQLPD_CACHE", str(sim_cache))
    places = data.sim_places([1], frames=24, num_points=64, stride=3.0, unit="scan",
                             sensors=["vlp16", "hdl64"])
    half = len(places) // 2
    assert len(places) == 2 * half and set(places.world.tolist()) == {0}
    np.testing.assert_allclose(places.positions[:half], places.positions[half:])
    assert not np.allclose(places.clouds[:half], places.clouds[half:])
    tuples = training_tuples(places.positions, 10.0, 50.0)
    assert half in tuples.positives[0], "the other sensor's scan of a place is its positive"
    with pytest.raises(Exception, match="sensors is empty"):
        data.sim_places([1], frames=24, num_points=64, sensors=[])
    with pytest.raises(ConfigError, match="each sensor once"):
        parse_train_config({**TINY, "data": {**TINY["data"], "sensors": ["vlp16", "vlp16"]}})


def test_a_trajectory_drive_may_name_its_own_sensors(monkeypatch: pytest.MonkeyPatch) -> None:
    from seqlpd.training import trainer

    seen: dict[str, object] = {}
    monkeypatch.setattr(trainer, "sim_places", lambda seeds, **kw: seen.update(kw))
    cfg = parse_train_config({**TINY, "data": {
        "source": "sim", "unit": "scan", "sensors": ["vlp16", "hdl64"],
        "train_trajectories": [{"seed": 11, "trajectory": "05.txt", "sensors": ["vlp16"]},
                               {"seed": 12, "trajectory": "08.txt"}]}})
    trainer.load_places(cfg.data, [0], training=True)
    assert seen["sensors"] == ["vlp16", "hdl64"]
    assert seen["trajectories"] == [(11, "05.txt", ["vlp16"]), (12, "08.txt", None)]


def test_init_weights_start_from_a_checkpoint_and_must_fit(tmp_path: Path) -> None:
    first = train(parse_train_config({**TINY, "out": str(tmp_path / "a"),
                                      "validate_every": 0}))
    assert first.last is not None
    cfg = parse_train_config({**TINY, "out": str(tmp_path / "b"), "epochs": 1,
                              "steps_per_epoch": 1, "init_weights": str(first.last)})
    res = train(cfg)
    # Validation before the first step sees the loaded network, not a random one.
    from seqlpd.nn.checkpoint import load_checkpoint
    from seqlpd.training.trainer import embed, load_places, network_inputs, recall_on

    model = load_checkpoint(first.last, architecture="lpd_light").model()
    val = load_places(cfg.data, cfg.data.val_seeds)
    want = recall_on(val, embed(model, network_inputs(val, "lpd_light"), torch.device("cpu")))
    assert res.untrained == want
    wrong = parse_train_config({**TINY, "out": str(tmp_path / "c"), "init_weights":
                                str(first.last), "model": {"output_dim": 8, "clusters": 4}})
    with pytest.raises(ConfigError, match="init_weights"):
        train(wrong)
    toy_scans = parse_train_config({**TINY, "out": str(tmp_path / "d"),
                                    "data": {**TINY["data"], "unit": "scan"}})
    with pytest.raises(ConfigError, match="source: sim"):
        train(toy_scans)


def test_ship_weights_refuses_no_gain_and_auto_picks_up(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from seqlpd.descriptors import learned
    from seqlpd.errors import DataError
    from seqlpd.nn.checkpoint import build_model, load_checkpoint, save_checkpoint
    from seqlpd.plugins.registry import build
    from seqlpd.training.export import ship_weights

    small = {"output_dim": 16, "clusters": 4}
    ck = save_checkpoint(tmp_path / "best.pt", build_model("lpd_light", **small), "lpd_light",
                         small, config={"data": {"train_seeds": [0, 1], "num_points": 64}})
    dest = tmp_path / "weights"
    dest.mkdir()
    same = {"seeds": [9], "trained": {"recall@1": 40.0}, "untrained": {"recall@1": 40.0}}
    with pytest.raises(DataError, match="does not beat"):
        ship_weights(ck, "lpd_light", same, "test recipe, not the paper's", dest)
    leak = {**same, "seeds": [1], "trained": {"recall@1": 60.0}}
    with pytest.raises(DataError, match="used in training"):
        ship_weights(ck, "lpd_light", leak, "test recipe, not the paper's", dest)
    entry = ship_weights(ck, "lpd_light", {**leak, "seeds": [9]}, "test, not the paper's", dest)
    assert entry["data_seeds"] == {"train": [0, 1], "validation": None, "held_out": [9]}
    half = load_checkpoint(dest / "lpd_light.pt")
    assert all(v.dtype == torch.float16 for v in half.state_dict.values()
               if v.is_floating_point())
    monkeypatch.setattr(learned, "WEIGHTS_DIR", dest)
    monkeypatch.setattr(learned, "MANIFEST", dest / "manifest.json")
    d = build("descriptor", "lpd_light", output_dim=16, device="cpu")
    assert d.input_points == 64          # the shipped checkpoint's training size
    out = d.describe([np.random.default_rng(0).normal(size=(200, 3))])
    assert out.shape == (1, 16) and np.isfinite(out).all()
    (dest / "lpd_light.pt").write_bytes(b"tampered")
    with pytest.raises(DataError, match="sha256"):
        build("descriptor", "lpd_light", output_dim=16).describe([np.ones((100, 3))])


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parents[1] / "configs" /
                                         "train").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_training_config_validates(path: Path) -> None:
    from seqlpd.training.config import load_train_config

    cfg = load_train_config(path)
    assert cfg.out.startswith("runs/") and cfg.data.train_seeds


def test_validation_radius_judges_retrievals_at_its_scale() -> None:
    """A retrieval 4.5 m off is true within 25 m and false within 4 m; radii must be > 0."""
    from seqlpd.training.data import PlaceSet
    from seqlpd.training.trainer import recall_on

    # Run 0: A at the origin, B 5.5 m up the road; run 1: q, 1 m from A, described as B.
    xy = np.array([[0.0, 0.0], [0.0, 5.5], [0.0, 1.0]])
    places = PlaceSet(np.zeros((3, 4, 3), np.float32), xy, np.array([0, 0, 1]),
                      np.zeros(3, dtype=np.int64))
    desc = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    assert recall_on(places, desc)["recall@1"] == pytest.approx(100.0)
    # Within 4 m, q's retrieval (B) is false; A still retrieves q, B has no true neighbour.
    assert recall_on(places, desc, radius=4.0)["recall@1"] == pytest.approx(50.0)
    with pytest.raises(ConfigError, match="val_radius"):
        parse_train_config({"data": {"val_radius": 0}})
    assert parse_train_config({"data": {"val_radius": 4}}).data.val_radius == 4.0
