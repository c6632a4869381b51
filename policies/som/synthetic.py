"""Synthetic data of thesis Section 4.7 (initialisation and growing studies) and a synthetic,
physics-free grasp training set shaped like Section 4.7.3's, for tests and reproductions.

The thesis gives the shapes but not every size; the choices here are stated in each docstring.
"""

from __future__ import annotations

import numpy as np

from tactile_envs.rotations import yaw_pitch_to_quat
from tactile_envs.validation import positive_float, positive_int

from .records import GraspDataset, pack_grasp_record

#: Training mugs of Table 4.5: name -> main-body (length, width, height) in metres.
TRAINING_MUG_DIMENSIONS: dict[str, tuple[float, float, float]] = {
    "thermos": (0.080, 0.079, 0.116),
    "blue": (0.086, 0.087, 0.101),
    "black": (0.082, 0.082, 0.096),
    "maxwell": (0.090, 0.089, 0.094),
    "stitch": (0.098, 0.090, 0.119),
    "doraemon": (0.089, 0.089, 0.153),
    "donald_duck": (0.091, 0.091, 0.122),
    "pluto": (0.114, 0.113, 0.094),
}
#: Novel mugs of Table 4.7.
NOVEL_MUG_DIMENSIONS: dict[str, tuple[float, float, float]] = {
    "sushi": (0.080, 0.080, 0.089),
    "piglet": (0.091, 0.091, 0.151),
    "stormtrooper": (0.101, 0.092, 0.094),
}

_CORE = (0.3, 0.7)  # "uniformly distributed within 0.3 <= x, y <= 0.7" (Section 4.7.1)


def _blob(rng: np.random.Generator, centre: tuple[float, float], n: int, half: float) -> np.ndarray:
    return np.asarray(centre) + rng.uniform(-half, half, size=(n, 2))


def outlier_dataset_1(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 4.5 data: 100 points uniform in [0.3, 0.7]^2 and 7 outliers in two far clusters.

    The outlier positions are not given; we put 4 points around (0.05, 0.95) and 3 around
    (0.95, 0.90), each within +-0.02. Returns ``(X, region)`` with region 0 for the core and 1, 2
    for the outlier clusters.
    """
    core = rng.uniform(*_CORE, size=(100, 2))
    X = np.vstack([core, _blob(rng, (0.05, 0.95), 4, 0.02), _blob(rng, (0.95, 0.90), 3, 0.02)])
    return X, np.repeat([0, 1, 2], [100, 4, 3])


def outlier_dataset_2(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 4.6 data: 3 clusters of 100 uniform points and 7 outliers drawn from two regions.

    Clusters: squares of side 0.2 centred at (0.25, 0.25), (0.75, 0.3), (0.5, 0.75); outliers:
    4 uniform in a 0.1-square at (0.95, 0.95), 3 at (0.05, 0.95). Regions 0-2 are the clusters,
    3 and 4 the outlier regions.
    """
    parts = [_blob(rng, c, 100, 0.1) for c in ((0.25, 0.25), (0.75, 0.3), (0.5, 0.75))]
    parts += [_blob(rng, (0.95, 0.95), 4, 0.05), _blob(rng, (0.05, 0.95), 3, 0.05)]
    return np.vstack(parts), np.repeat([0, 1, 2, 3, 4], [100, 100, 100, 4, 3])


def outlier_dataset_3(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 4.7 data: 100 points uniform in [0.3, 0.7]^2 and 10 outliers in four regions.

    Regions (3, 3, 2, 2 points within +-0.02): two far corners (0.05, 0.05), (0.95, 0.95) and two
    near the core, (0.85, 0.25), (0.15, 0.75). Region 0 is the core.
    """
    core = rng.uniform(*_CORE, size=(100, 2))
    centres = ((0.05, 0.05), (0.95, 0.95), (0.85, 0.25), (0.15, 0.75))
    parts = [core] + [_blob(rng, c, n, 0.02) for c, n in zip(centres, (3, 3, 2, 2))]
    return np.vstack(parts), np.repeat([0, 1, 2, 3, 4], [100, 3, 3, 2, 2])


def concentric_circles(
    rng: np.random.Generator,
    n_circles: int = 7,
    n_per_circle: int = 100,
    spacing: float = 0.45,
) -> np.ndarray:
    """Section 4.7.2's first dataset: points uniform in angle on ``n_circles`` concentric circles.

    Radii ``spacing * (1, ..., n_circles)``. The thesis gives 7 circles of 100 points but no radii;
    ``spacing = 0.45`` is the one value we calibrated: with it the proposed growing (thresholds
    0.2 / 0.3) converges to about the thesis's 126 centroids. Everything else is then a prediction.
    """
    n_circles = positive_int(n_circles, "n_circles")
    n_per_circle = positive_int(n_per_circle, "n_per_circle")
    spacing = positive_float(spacing, "spacing")
    r = np.repeat(np.arange(1, n_circles + 1) * spacing, n_per_circle)
    theta = rng.uniform(0.0, 2.0 * np.pi, size=r.size)
    return np.column_stack([r * np.cos(theta), r * np.sin(theta)])


def flower(
    rng: np.random.Generator,
    n: int = 600,
    radius: float = 1.5,
    petals: int = 6,
) -> np.ndarray:
    """Section 4.7.2's second dataset: ``n`` points uniform in a rose ``r <= R |cos(p theta / 2)|``.

    The thesis shows a flower of 600 points without its equation; a ``petals``-petal rose of radius
    ``R = 1.5`` is our choice, calibrated so that the proposed growing (0.1 / 0.2) ends near the
    thesis's 51 centroids.
    """
    n = positive_int(n, "n")
    radius = positive_float(radius, "radius")
    petals = positive_int(petals, "petals")
    out: list[np.ndarray] = []
    total = 0
    while total < n:
        p = rng.uniform(-radius, radius, size=(2 * n, 2))
        r = np.hypot(p[:, 0], p[:, 1])
        theta = np.arctan2(p[:, 1], p[:, 0])
        keep = p[r <= radius * np.abs(np.cos(0.5 * petals * theta))]
        out.append(keep)
        total += keep.shape[0]
    return np.vstack(out)[:n]


def synthetic_grasp_dataset(
    rng: np.random.Generator,
    n_per_object_task: int = 12,
    mugs: dict[str, tuple[float, float, float]] | None = None,
    yaw_angles: tuple[float, ...] = (0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi),
    noise: float = 0.01,
) -> GraspDataset:
    """A physics-free stand-in for the demonstrated training set of Section 4.7.3.

    For each mug and task, ``n_per_object_task`` grasps with the mug (its handle) turned to one of
    ``yaw_angles``. Transportation (task 0): top grasp, approach = the thumb's horizontal pointing
    direction (opposite the handle), ball-grasp joints, palm above the rim. Delivery (task 1): side
    grasp, approach = horizontal pointing direction of the hand, wrap-grasp joints, palm at the
    body's side (upper part when the mug is taller than 0.12 m). Kinematics depend smoothly on the
    dims, so the grasp for the nearest dims is the right answer; ``noise`` is the relative jitter.
    Not physically validated: the MuJoCo demonstrator replaces it.
    """
    n = positive_int(n_per_object_task, "n_per_object_task")
    mugs = TRAINING_MUG_DIMENSIONS if mugs is None else mugs
    recs: list[np.ndarray] = []
    names: list[str] = []
    for name, dims in mugs.items():
        L, W, H = dims
        for task in (0, 1):
            for i in range(n):
                yaw = float(yaw_angles[i % len(yaw_angles)]) + rng.normal(0.0, 0.02)
                approach = np.array([np.cos(yaw), np.sin(yaw), 0.0])
                width = max(L, W)
                jit = 1.0 + noise * rng.standard_normal(17)
                if task == 0:
                    joints = np.array([0.6, 0.3, 0.3, 0.3]) * jit[:4]
                    vel = np.array([1.0, 1.0, 0.9]) * jit[4:7]
                    pos = np.array([0.0, 0.0, 0.5 * H + 0.03]) * jit[7:10]
                    quat = yaw_pitch_to_quat(yaw, np.pi)
                    gauge = np.array([0.2, 0.2, 0.25]) * (width / 0.09) * jit[14:17]
                else:
                    joints = np.array([0.0, 0.1, 0.1, 0.1]) * jit[:4]
                    vel = np.array([1.0, 1.0, 0.85]) * jit[4:7]
                    z = 0.5 * H - 0.06 if H > 0.12 else 0.0
                    pos = np.r_[-(0.5 * width + 0.03) * approach[:2], z] * jit[7:10]
                    quat = yaw_pitch_to_quat(yaw, 0.5 * np.pi)
                    gauge = np.array([0.3, 0.3, 0.35]) * (width / 0.09) * jit[14:17]
                quat = quat + noise * rng.standard_normal(4)
                recs.append(
                    pack_grasp_record(
                        task=task,
                        approach=approach,
                        object_dims=np.asarray(dims) * (1.0 + 0.2 * noise * rng.standard_normal(3)),
                        joint_init=joints,
                        finger_velocity=vel,
                        hand_position=pos,
                        hand_quaternion=quat,
                        strain_gauge=gauge,
                    )
                )
                names.append(name)
    return GraspDataset(np.asarray(recs), np.asarray(names), metadata={"source": "synthetic"})
