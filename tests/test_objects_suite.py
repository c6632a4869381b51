"""The object suite: splits, determinism, watertight families, the disk cache, the env."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from tactile_envs.exploration.placement import ObjectSampler
from tactile_envs.objects import make_object
from tactile_envs.objects import suite as S

# One id per family (id % 5 is the family), plus a second composite and thin part.
FAMILY_IDS = [0, 1, 2, 3, 4, 7, 8]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A private suite cache for the module (nothing is written to the user's cache)."""
    folder = tmp_path_factory.mktemp("suite_cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("TACTILE_ENVS_CACHE", str(folder))
    yield folder
    mp.undo()


@pytest.fixture(scope="module")
def built(cache):
    return {i: S.suite_object(i) for i in FAMILY_IDS}


def test_splits_are_disjoint_and_large_enough():
    ranges = {name: S.suite_ids(name) for name in S.SPLITS}
    assert len(ranges["train"]) >= 1000 and len(ranges["val"]) >= 100
    assert len(ranges["test"]) >= 100
    sets = {k: set(v) for k, v in ranges.items()}
    assert not sets["train"] & sets["test"] and not sets["train"] & sets["val"]
    assert not sets["val"] & sets["test"]
    assert set().union(*sets.values()) == set(range(S.SUITE_SIZE))
    # every family in every split
    for ids in ranges.values():
        assert {S.family_of(i) for i in list(ids)[:10]} == set(S.FAMILIES)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("suite:bogus", "unknown suite split 'bogus'; allowed: train, val, test"),
        ("suite:test:5", "suite id 5 is not in split 'test', whose ids are 9000-9999"),
        ("suite:10000", "suite id must be in 0-9999, got 10000"),
        ("suite:train", "is a split of the object suite, not one object"),
    ],
)
def test_bad_specs_name_what_is_allowed(spec, match):
    with pytest.raises(ValueError, match=match):
        make_object(spec)


def test_suite_objects_take_no_builder_options():
    with pytest.raises(ValueError, match="take no builder options"):
        make_object("suite:1", n_points=10)


def test_unknown_split_fails_when_the_env_sampler_is_made():
    with pytest.raises(ValueError, match="unknown suite split 'tset'"):
        ObjectSampler.create("suite:tset")


@pytest.mark.parametrize("object_id", FAMILY_IDS)
def test_every_family_is_watertight_with_reference_points(built, object_id):
    obj = built[object_id]
    mesh = obj.mesh
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert len(obj.faces) <= S.SUITE_MAX_FACES
    assert obj.info["family"] == S.family_of(object_id)
    size = float(obj.extent.max())
    if obj.info["family"] == "mug":
        assert 0.07 <= size <= 0.18
    else:
        assert S.SIZE_RANGE[0] - 1e-9 <= size <= S.SIZE_RANGE[1] + 1e-9
    assert abs(obj.bounds[0, 2]) < 1e-4  # resting on z = 0
    np.testing.assert_allclose(obj.bounds[0, :2], -obj.bounds[1, :2], atol=1e-9)
    pts = obj.reference_points
    assert pts.shape == (S.SUITE_N_POINTS, 3)
    assert np.abs(obj.signed_distance(pts)).max() < 1e-6
    np.testing.assert_allclose(np.linalg.norm(obj.reference_normals, axis=1), 1.0, atol=1e-9)
    # outward normals: a step along them leaves the solid
    step = 2e-3 * obj.diagonal
    assert np.mean(obj.contains(pts + step * obj.reference_normals)) < 0.01
    assert np.mean(obj.contains(pts - step * obj.reference_normals)) > 0.97


def test_cached_object_equals_the_built_one(built):
    for i in (0, 4):
        again = S.suite_object(i)
        assert again.info["source"] == "cache" and built[i].info["source"] == "built"
        assert again.info["digest"] == built[i].info["digest"]
        np.testing.assert_array_equal(again.vertices, built[i].vertices)
        np.testing.assert_array_equal(again.reference_points, built[i].reference_points)
        probe = built[i].reference_points[::50] + 0.003
        np.testing.assert_allclose(
            again.signed_distance(probe), built[i].signed_distance(probe), atol=1e-12
        )
    assert type(S.suite_object(4)).__name__ == "MugObject"


def test_the_cached_reference_gamma_is_the_computed_one_and_old_files_gain_it(built):
    """The cache keeps the reference points' surface variation (the featured-area metric's
    ranking, pose-free): a cached object's equals the direct computation on its points, bit for
    bit; a cache file written without it (an earlier release) gets it on its first load; a
    resized object computes its own."""
    from tactile_envs.gpis.surface import surface_variation
    from tactile_envs.io import atomic_save_npz, load_versioned_npz

    path = S.suite_cache_dir() / "superquadric_00000.npz"
    header, arrays = load_versioned_npz(path, S._KIND, S.SUITE_VERSION, S._ARRAYS)
    direct = surface_variation(built[0].reference_points, 16)
    np.testing.assert_array_equal(arrays["reference_gamma"], direct)
    np.testing.assert_array_equal(S.suite_object(0).reference_gamma, direct)
    del arrays["reference_gamma"]
    atomic_save_npz(path, header, arrays)  # as an earlier release wrote it
    again = S.suite_object(0)
    assert again.info["source"] == "cache"
    np.testing.assert_array_equal(again.reference_gamma, direct)
    _, upgraded = load_versioned_npz(path, S._KIND, S.SUITE_VERSION, S._ARRAYS)
    np.testing.assert_array_equal(upgraded["reference_gamma"], direct)
    # what the registry hands out (a copy) and a pickled object keep it: nothing recomputes it
    from tactile_envs.objects import make_object

    handed = make_object("suite:0")
    assert "reference_gamma" in handed.__dict__  # set, not computed on first use
    np.testing.assert_array_equal(handed.reference_gamma, direct)
    back = pickle.loads(pickle.dumps(handed))
    np.testing.assert_array_equal(back.__dict__["reference_gamma"], direct)
    assert not back.reference_gamma.flags.writeable
    small = S.suite_object(0, size=0.05)
    np.testing.assert_array_equal(
        small.reference_gamma, surface_variation(small.reference_points, 16)
    )


def test_same_id_same_mesh_digest_in_a_fresh_build(built, tmp_path, monkeypatch):
    monkeypatch.setenv("TACTILE_ENVS_CACHE", str(tmp_path))
    fresh = S.suite_object(2)
    assert fresh.info["source"] == "built"
    assert fresh.info["digest"] == built[2].info["digest"]
    assert S.mesh_digest(fresh.vertices, fresh.faces) == fresh.info["digest"]
    assert built[1].info["digest"] != built[2].info["digest"]


def test_corrupt_cache_file_is_rebuilt(built, cache):
    path = S.suite_cache_dir() / "blob_00001.npz"
    assert path.is_file()
    path.write_bytes(b"not an npz")
    obj = S.suite_object(1)
    assert obj.info["source"] == "built" and obj.info["digest"] == built[1].info["digest"]


def test_size_rescales_uniformly(built):
    obj = make_object("suite:3", size=0.1)
    assert obj.extent.max() == pytest.approx(0.1)
    assert np.abs(obj.signed_distance(obj.reference_points)).max() < 1e-6
    mug = make_object("suite:4", size=0.2)
    assert mug.extent.max() == pytest.approx(0.2)
    assert mug.lip_height == pytest.approx(built[4].lip_height * mug.info["size_factor"])


def test_sampler_draws_ids_of_the_split_from_the_env_rng():
    sampler = ObjectSampler.create(["suite:test", "duck"])
    rng = np.random.default_rng(0)
    specs = [sampler.sample(rng, {}).spec for _ in range(200)]
    ids = [int(s.split(":")[1]) for s in specs if s.startswith("suite:")]
    assert 60 < len(ids) < 140 and all(i in S.suite_ids("test") for i in ids)
    assert len(set(ids)) > 0.8 * len(ids)  # a new object most episodes
    rng2 = np.random.default_rng(0)
    assert [sampler.sample(rng2, {}).spec for _ in range(200)] == specs
    one = sampler.sample(np.random.default_rng(1), {"object": "suite:val"}).spec
    assert int(one.split(":")[1]) in S.suite_ids("val")


@pytest.mark.slow
def test_env_runs_on_a_suite_split(cache):
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    env = gym.make("TactileExploration-v0", object="suite:val", R=16, K=16, touch_budget=2)
    obs, _ = env.reset(seed=3)
    name = env.unwrapped.task.obj.name
    assert int(name.split("_")[1]) in S.suite_ids("val")
    obs, reward, *_ = env.step(env.action_space.sample())
    assert np.isfinite(reward)
    env.close()
