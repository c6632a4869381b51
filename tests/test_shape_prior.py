"""The learned shape prior: its conditioning, the GPIS with a refitted learned mean, model files,
the shipped model, and a small training run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tactile_envs.gpis import GPISPosterior, Region, SquaredExponentialKernel
from tactile_envs.io import sha256_file
from tactile_envs.shape_prior import (
    LearnedShapePrior,
    ShapeBasis,
    check_prior_mean,
    default_model_path,
    load_basis,
    resolve_prior_mean,
)
from tactile_envs.shape_prior.data import lattice_points, region_frame_sdf

REPO = Path(__file__).resolve().parent.parent


def _toy_basis(rank: int = 3, b: int = 9, variant: str = "basis") -> ShapeBasis:
    """Spheres of radius ~0.5 around the origin plus smooth random fields: a tiny basis."""
    rng = np.random.default_rng(0)
    u = lattice_points(b)
    mean = (np.linalg.norm(u, axis=1) - 0.5).reshape(b, b, b)
    comps = []
    for _ in range(rank):
        c = np.cos(u @ rng.normal(size=3) + rng.uniform(0, 6.28))
        comps.append(c / np.linalg.norm(c))
    comps = np.linalg.qr(np.stack(comps).T)[0].T
    return ShapeBasis(
        mean.astype(np.float32),
        comps.reshape(rank, b, b, b).astype(np.float32),
        np.array([0.5, 0.2, 0.1][:rank]),
        rng.normal(size=(20, rank)).astype(np.float32),
        margin=0.2,
        surface_noise=1e-3,
        variant=variant,
    )


def test_basis_fit_is_the_bayesian_linear_posterior_mean():
    """Contacts and normals: the coefficients equal the closed-form Gaussian posterior mean."""
    basis = _toy_basis()
    rng = np.random.default_rng(1)
    s = rng.uniform(-0.6, 0.6, (7, 3))
    n = rng.normal(size=(7, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    fit = basis.fit(s, n, None, contact_noise=2e-3)
    m0, ph, gm0, gph = basis.features(s)
    a = np.concatenate([ph, gph.reshape(-1, basis.rank)])
    y = np.concatenate([-m0, (n - gm0).reshape(-1)])
    noise = np.concatenate([np.full(7, 3e-3), np.full(21, basis.normal_noise)])
    lam = np.diag(basis.variances)
    direct = lam @ a.T @ np.linalg.solve(a @ lam @ a.T + np.diag(noise), y)
    np.testing.assert_allclose(fit.coefficients, direct, rtol=0, atol=1e-8)


def test_features_are_trilinear_and_gradients_match_finite_differences():
    basis = _toy_basis()
    mean = basis.fit(np.zeros((0, 3)), None, None)  # no touches: the mean shape
    b = basis.lattice
    nodes = lattice_points(b)[[0, 17, 300, b**3 - 1]]
    np.testing.assert_allclose(mean(nodes), basis.mean.reshape(-1)[[0, 17, 300, b**3 - 1]])
    p = np.array([[0.13, -0.31, 0.42], [-0.7, 0.05, 0.2]])
    h = 1e-6
    fd = np.stack([(mean(p + h * e) - mean(p - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(mean.gradient(p), fd, rtol=0, atol=1e-6)


def test_template_variant_picks_the_library_shape_that_made_the_touches():
    basis = _toy_basis(variant="template")
    k = 13
    field = basis.field(basis.coefficients[k]).reshape((basis.lattice,) * 3)
    from tactile_envs.shape_prior.validation import surface_samples

    if field.min() >= 0 or field.max() <= 0:
        pytest.skip("toy template without a surface")
    s, _ = surface_samples(field, 12, np.random.default_rng(0))
    fit = basis.fit(s)
    assert fit.template == k
    np.testing.assert_allclose(fit.coefficients, basis.coefficients[k].astype(np.float64))


@pytest.mark.parametrize("with_normals", [False, True])
def test_fit_cache_gives_the_uncached_fit_and_the_direct_library_errors(with_normals):
    """An episode's refits share a FitCache (touches only grow; a look-ahead branches off with its
    own touch): every fit equals a fit with no cache exactly, whatever the cache held, and the
    cached library errors equal the direct float32 formula."""
    import copy
    import pickle

    from tactile_envs.shape_prior.model import FitCache

    basis = load_basis()
    rng = np.random.default_rng(3)
    d = rng.normal(size=(20, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    surface, normals = 0.45 * d, d
    free = 0.8 * rng.normal(size=(40, 3)).clip(-1, 1)
    cache = FitCache()
    branch = np.array([[0.1, 0.5, -0.2]])
    calls = [(n, False) for n in range(4, 12)] + [(11, True), (12, True), (12, False), (9, False)]
    for n, branched in calls:
        s, nn, f = surface[:n], normals[:n] if with_normals else None, free[: 2 * n]
        if branched:
            s = np.concatenate([s, branch])
            nn = None if nn is None else np.concatenate([nn, branch / np.linalg.norm(branch)])
        got = basis.fit(s, nn, f, cache=cache)
        want = basis.fit(s, nn, f)
        assert np.array_equal(got.coefficients, want.coefficients), (n, branched)
        assert got.template == want.template
    # the library errors against the formula
    sv = basis.surface_noise
    m0, ph, gm0, gph = basis.features(s, gradient=with_normals)
    rows, rhs = [ph / np.sqrt(sv)], [-m0 / np.sqrt(sv)]
    if with_normals:
        rows.append(gph.reshape(-1, basis.rank) / np.sqrt(basis.normal_noise))
        rhs.append((nn - gm0).reshape(-1) / np.sqrt(basis.normal_noise))
    a, b = np.concatenate(rows).astype(np.float32), np.concatenate(rhs).astype(np.float32)
    direct = ((a @ basis._library.T - b[:, None]) ** 2).sum(axis=0, dtype=np.float64)
    err = cache.library_errors(basis, s, nn, sv)
    np.testing.assert_allclose(err, direct, rtol=1e-5)
    assert copy.deepcopy(cache) is cache  # look-ahead copies share it
    assert pickle.loads(pickle.dumps(cache))._errors is None  # a worker gets an empty one


def _posterior(prior, region):
    return GPISPosterior.for_region(
        region, 10, SquaredExponentialKernel(1.0, 0.25, 0.05), prior_mean=prior
    )


def test_gpis_with_a_learned_mean_incremental_equals_batch():
    """Touches one at a time (refitting the mean after each) end in the state of one batch
    solve with the final mean: the GP on the residual stays exact."""
    region = Region([-0.1] * 3, [0.1] * 3)
    model = LearnedShapePrior(_toy_basis(), fallback=False)
    rng = np.random.default_rng(2)
    pts = rng.uniform(-0.5, 0.5, (6, 3))
    post = _posterior(model, region)
    for i, p in enumerate(pts):
        post.add_surface_point(p)
        post.add_exterior_points(p[None, :] * 1.8, 1.0) if i % 2 else None
        post.mean_grid()
    final = post.prior_mean
    x, y = post.observations
    # the direct batch solve (Eq. 3.7, 3.8) with the final mean; exterior and interior rows are
    # signs under a signed-distance mean: residual max(d - m, 0) / min(-d - m, 0)
    m = final(x)
    d = final.sign_margin
    r = np.where(y > 0, np.maximum(d - m, 0.0), np.where(y < 0, np.minimum(-d - m, 0.0), -m))
    k = post.kernel
    sxx = k.cross(x, x) + np.diag(post.noise_variances + post.jitter)
    g = post.grid.points
    kgx = k.cross(g, x)
    mean = final(g) + kgx @ np.linalg.solve(sxx, r)
    var = k.signal_var - np.einsum("ij,ji->i", kgx, np.linalg.solve(sxx, kgx.T))
    np.testing.assert_allclose(post.mean_grid().reshape(-1), mean, rtol=0, atol=1e-8)
    np.testing.assert_allclose(post.variance_grid().reshape(-1), var, rtol=0, atol=1e-8)
    # the mean was refitted: it is not the starting mean shape
    assert not np.allclose(final.coefficients, 0.0)


def _sphere_points(centre, radius, n, seed):
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(centre) + radius * d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize(
    ("centre", "radius", "expected"),
    [((0.0, 0.0, 0.0), 0.5, "LearnedShapeMean"), ((0.4, 0.3, -0.2), 0.3, "SphereMean")],
)
def test_the_hypothesis_that_predicts_the_touches_becomes_the_prior(centre, radius, expected):
    """Touches (a contact and the start of its approach line) of the toy basis's own mean shape
    keep the learned prior; touches of a small off-centre sphere, which the basis cannot
    represent, switch it to the sphere prior (the plain one: +-1 exterior values)."""
    region = Region([-0.1] * 3, [0.1] * 3)
    post = _posterior(LearnedShapePrior(_toy_basis()), region)
    c = np.asarray(centre)
    for p in _sphere_points(centre, radius, 16, 3):
        post.add_surface_point(p)
        post.add_exterior_point(p + 0.6 * (p - c) / np.linalg.norm(p - c))
        post.mean_grid()
    assert type(post.prior_mean).__name__ == expected
    lead = np.diff(post._evidence)[0]  # sphere score - learned score
    assert (lead > 0) == (expected == "LearnedShapeMean")
    if expected == "SphereMean":
        assert not getattr(post.prior_mean, "signed_distance", False)  # the sphere prior itself


def test_the_touch_score_is_the_error_of_the_predicted_hit_along_the_approach_line():
    """A hypothesis's score of one touch is how far from the contact its GP posterior mean first
    reaches zero along the touch's approach line; a contact without a line is scored by the
    first-order distance |mu| / |grad mu|. Checked against a direct evaluation."""
    from tactile_envs.gpis.prior import SphereMean

    post = GPISPosterior(SquaredExponentialKernel(1.0, 0.25, 0.05), prior_mean=0.0, anchors=None)
    post.add_surface_points(_sphere_points((0, 0, 0), 0.5, 6, 1))
    post.flush()
    hyps = (SphereMean(np.zeros(3), 0.3), SphereMean(np.zeros(3), 0.5))
    start, contact = np.array([-1.0, 0.1, 0.0]), np.array([-0.45, 0.1, 0.0])
    pts = np.stack([contact, start])
    scores = post._predictive_scores(hyps, pts, np.array([0.0, 1.0]), np.zeros(2, np.int8))
    t = np.linspace(0.0, 1.2, 12001)
    u = (contact - start) / np.linalg.norm(contact - start)
    want = []
    for h in hyps:
        post.set_prior_mean(h)
        mu = post.predict(start + t[:, None] * u, return_var=False)
        want.append(abs(t[np.argmax(mu <= 0)] - np.linalg.norm(contact - start)))
    np.testing.assert_allclose(scores, want, atol=2e-3)
    # the same contact alone: the Newton distance to each hypothesis's posterior surface
    lone = post._predictive_scores(hyps, contact[None], np.zeros(1), np.zeros(1, np.int8))
    for h, got in zip(hyps, lone):
        post.set_prior_mean(h)
        mu = post.predict(contact[None], return_var=False)[0]
        g = np.linalg.norm(post.predict_gradient(contact[None])[0])
        assert got == pytest.approx(abs(mu) / g, rel=1e-6)


def _final_prior(obj: str, seed: int, touches: int = 30) -> str:
    import gymnasium as gym

    import tactile_envs  # noqa: F401
    from policies import make_policy
    from policies.rollout import run_episode

    env = gym.make(
        "TactileExploration-v1",
        object=obj,
        R=24,
        K=64,
        touch_budget=touches,
        max_episode_steps=touches,
        randomize_pose=True,
        prior_mean="learned",
        metric_points=200,
    )
    try:
        run_episode(env, make_policy("multi_fidelity", env, seed=seed), seed=seed)
        return type(env.unwrapped.estimator.posterior.prior_mean).__name__
    finally:
        env.close()


def test_a_shape_outside_the_suite_falls_back_to_the_sphere_and_a_suite_shape_does_not():
    """The multi-fidelity sampler's episodes with the shipped model: the rubber duck (an analytic
    composite, no suite family) ends on the sphere prior, held-out suite objects (a composite and
    a thin part of the test split) on the learned shape (measured at 50 touches, 3 seeds each: duck
    sphere 3/3, suite:9002 and suite:9003 learned 3/3; run here at 30)."""
    assert [_final_prior("duck", s) for s in (0, 1)] == ["SphereMean"] * 2
    assert [_final_prior(o, 0) for o in ("suite:9002", "suite:9003")] == ["LearnedShapeMean"] * 2


def test_prior_mean_settings_are_checked():
    assert check_prior_mean(0) == 0.0
    assert check_prior_mean("learned") == "learned"
    for bad in ("learnt", "learned:", float("nan"), True, None, [1]):
        with pytest.raises(ValueError, match="'sphere', 'learned', 'learned:PATH'"):
            check_prior_mean(bad)


def test_model_files_refuse_clearly(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        resolve_prior_mean(f"learned:{tmp_path / 'nope.npz'}")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.npz"):
        resolve_prior_mean(f"learned:{bad}")
    good = tmp_path / "m.npz"
    _toy_basis().save(good)
    assert isinstance(resolve_prior_mean(f"learned:{good}", margin=0.2), LearnedShapePrior)
    with pytest.raises(ValueError, match="region_margin=0.2.*0.3"):
        resolve_prior_mean(f"learned:{good}", margin=0.3)
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    with pytest.raises(ValueError, match="region_margin"):
        gym.make("TactileExploration-v1", prior_mean=f"learned:{good}", region_margin=0.5)
    with pytest.raises(ValueError, match="prior_mean must be"):
        gym.make("TactileExploration-v1", prior_mean="gaussian")


def test_shipped_model_matches_its_manifest_and_loads_without_a_gpu():
    path = default_model_path()
    manifest = json.loads(path.with_suffix(".json").read_text())
    assert manifest["model_sha256"] == sha256_file(path)
    assert path.stat().st_size < 10e6
    basis = load_basis()
    assert basis.margin == 0.2 and basis.rank == manifest["config"]["rank"]
    assert manifest["data"]["train"]["split"] == "suite:train"


def _initial_estimate_error(prior: str, obj: str, yaw: float) -> float:
    import gymnasium as gym

    import tactile_envs  # noqa: F401

    env = gym.make(
        "TactileExploration-v1", object=obj, R=24, K=16, prior_mean=prior, metric_points=500
    )
    _, info = env.reset(seed=0, options={"yaw": yaw})
    env.close()
    return info["chamfer_norm"]


def test_learned_prior_beats_the_sphere_from_the_initial_touches_on_held_out_objects():
    """Held-out suite objects (test split, two of each family), no touch beyond the six
    initial ones: the learned prior's estimate is closer to the truth in the mean (measured:
    Chamfer 0.038 against the sphere's 0.050)."""
    objs = [f"suite:{9000 + i}" for i in range(10)]
    learned = [_initial_estimate_error("learned", o, 0.7) for o in objs]
    sphere = [_initial_estimate_error("sphere", o, 0.7) for o in objs]
    assert np.mean(learned) < 0.9 * np.mean(sphere), (learned, sphere)


def test_the_env_contact_noise_reaches_the_learned_prior_in_normalised_units():
    """A 2 mm contact noise: the estimate's learned prior adds (0.002 * region scale)^2 to its
    basis's surface error, so the same contacts fit less tightly; 0 gives the noiseless fit."""
    import gymnasium as gym

    def prior_of(noise: float):
        env = gym.make(
            "TactileExploration-v1",
            object="suite:9001",
            R=16,
            K=16,
            prior_mean="learned",
            contact_noise=noise,
        )
        env.reset(seed=3)
        est = env.unwrapped._task.estimator
        model = est.posterior._model
        env.close()
        return model, est.region.scale

    noisy, scale = prior_of(0.002)
    assert noisy.contact_noise == pytest.approx((0.002 * scale) ** 2, rel=1e-12)
    assert 2e-4 < noisy.contact_noise < 1e-3  # about the basis's own error: it matters
    quiet, _ = prior_of(0.0)
    assert quiet.contact_noise == 0.0
    rng = np.random.default_rng(0)
    s = rng.uniform(-0.5, 0.5, (8, 3))
    a = noisy.basis.fit(s, None, None, contact_noise=noisy.contact_noise).coefficients
    b = quiet.basis.fit(s, None, None, contact_noise=quiet.contact_noise).coefficients
    assert np.linalg.norm(a) < np.linalg.norm(b)  # more noise: coefficients shrink to the mean


def test_two_processes_give_identical_learned_estimates():
    code = (
        "import numpy as np, gymnasium as gym, tactile_envs;"
        "env = gym.make('TactileExploration-v1', object='suite:9001', R=16, K=16,"
        " prior_mean='learned');"
        "obs, _ = env.reset(seed=3); obs, *_ = env.step(0);"
        "print(repr(float(np.sum(obs['mean'].astype(np.float64)))))"
    )
    out = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        .stdout.strip()
        .splitlines()[-1]
        for _ in range(2)
    ]
    assert out[0] == out[1]


def test_region_frame_sdf_is_the_scaled_signed_distance():
    from tactile_envs.objects import make_object

    obj = make_object("duck")
    sdf, region = region_frame_sdf(obj, 0.0, 0.2, 12)
    pts = region.to_world(lattice_points(12))
    np.testing.assert_allclose(
        sdf.reshape(-1), obj.signed_distance(pts) * region.scale, rtol=1e-5, atol=1e-6
    )
    extent = np.ptp(obj.mesh.vertices, axis=0).max()
    assert region.scale == pytest.approx(2.0 / (1.4 * extent))


def test_train_prior_runs_resumes_and_writes_a_manifest(tmp_path):
    from tactile_scripts import train_prior

    args = [
        "--work",
        str(tmp_path / "w"),
        "--out",
        str(tmp_path / "m.npz"),
        "--train-objects",
        "10",
        "--val-objects",
        "5",
        "--yaws",
        "1",
        "--lattice",
        "12",
        "--rank",
        "4",
        "--chunk",
        "5",
    ]
    assert train_prior.main(args) == 0
    chunks = sorted((tmp_path / "w" / "data").glob("*.npz"))
    assert len(chunks) == 3
    first = chunks[0].stat().st_mtime_ns
    chunks[-1].unlink()  # a run killed before its last chunk
    with pytest.raises(SystemExit, match="--resume"):
        train_prior.main(args)
    assert train_prior.main([*args, "--resume"]) == 0
    assert chunks[0].stat().st_mtime_ns == first  # kept, not rebuilt
    manifest = json.loads((tmp_path / "m.json").read_text())
    assert manifest["model_sha256"] == sha256_file(tmp_path / "m.npz")
    assert ShapeBasis.load(tmp_path / "m.npz").lattice == 12
    # the fit stage may change on resume; the data settings may not
    assert train_prior.main([*args, "--rank", "3", "--resume"]) == 0
    assert ShapeBasis.load(tmp_path / "m.npz").rank == 3
    with pytest.raises(SystemExit, match="yaws"):
        train_prior.main([*args, "--yaws", "2", "--resume"])
