"""Physics-free self-organising-map grasp codebooks (thesis Chapter 4).

- :class:`BatchSOM`: batch-learning SOM, Eq. 4.1-4.4 (weight-space or lattice neighbourhood).
- :func:`initial_neurons` and friends: Gaussian-kernel (Eq. 4.6-4.8, Table 4.1), Euclidean
  (Eq. 4.14), Kaufman (Table 2.2), random partition, Forgy, k-means++.
- :class:`AutoGrowingSOM` (Table 4.2) and :class:`DensityGrowingSOM` (the comparison of 4.7.2).
- Grasp records psi (Eq. 4.5, Table 4.6): :data:`GRASP_RECORD_FIELDS`, pack/unpack (re-exported
  from :mod:`tactile_envs.grasp_records`, shared with the simulator), per-step scaling,
  :class:`GraspDataset` files.
- :class:`MultiStepSOM` -> :class:`GraspCodebook` (Fig. 4.3, Eq. 4.11), selection (Fig. 4.4) and
  update (Section 4.6.2); baselines with the same ``select`` interface.
- :data:`TRAINING_MUG_DIMENSIONS`, :data:`NOVEL_MUG_DIMENSIONS`: the main-body dims of the mugs of
  Tables 4.5 / 4.7 for the synthetic data (the registry names are
  :data:`tactile_envs.objects.TRAINING_MUGS` / :data:`~tactile_envs.objects.NOVEL_MUGS`).

The estimators are scikit-learn estimators (``get_params`` / ``set_params`` / ``clone``). Grasp
planners that query these codebooks for a trial are in :mod:`policies.grasping`.
"""

from .baselines import KMeansCodebook, NearestNeighbourGrasp, RandomCodebookGrasp
from .growing import AutoGrowingSOM, DensityGrowingSOM
from .initialization import (
    INIT_METHODS,
    euclidean_init_indices,
    gaussian_kernel,
    gaussian_kernel_init_indices,
    initial_neurons,
    kaufman_init_indices,
    random_partition_init,
)
from .multistep import (
    CODEBOOK_VERSION,
    GraspCandidate,
    GraspCodebook,
    MultiStepSOM,
    UpdateResult,
    novel_grasp_record,
    two_k_rule,
)
from .records import (
    DEFAULT_TASK_NAMES,
    FIELD_SLICES,
    GRASP_DATASET_VERSION,
    GRASP_RECORD_DIM,
    GRASP_RECORD_FIELDS,
    STEP_FIELDS,
    GraspDataset,
    StepScaler,
    canonical_quaternion,
    load_grasp_dataset,
    pack_grasp_record,
    save_grasp_dataset,
    task_one_hot,
    unpack_grasp_record,
)
from .som import BatchSOM, batch_som_update, cluster_distortions, sigma_h_schedule
from .synthetic import NOVEL_MUG_DIMENSIONS, TRAINING_MUG_DIMENSIONS, synthetic_grasp_dataset

__all__ = [
    "CODEBOOK_VERSION",
    "DEFAULT_TASK_NAMES",
    "FIELD_SLICES",
    "GRASP_DATASET_VERSION",
    "GRASP_RECORD_DIM",
    "GRASP_RECORD_FIELDS",
    "INIT_METHODS",
    "NOVEL_MUG_DIMENSIONS",
    "STEP_FIELDS",
    "TRAINING_MUG_DIMENSIONS",
    "AutoGrowingSOM",
    "BatchSOM",
    "DensityGrowingSOM",
    "GraspCandidate",
    "GraspCodebook",
    "GraspDataset",
    "KMeansCodebook",
    "MultiStepSOM",
    "NearestNeighbourGrasp",
    "RandomCodebookGrasp",
    "StepScaler",
    "UpdateResult",
    "batch_som_update",
    "canonical_quaternion",
    "cluster_distortions",
    "euclidean_init_indices",
    "gaussian_kernel",
    "gaussian_kernel_init_indices",
    "initial_neurons",
    "kaufman_init_indices",
    "load_grasp_dataset",
    "novel_grasp_record",
    "pack_grasp_record",
    "random_partition_init",
    "save_grasp_dataset",
    "sigma_h_schedule",
    "synthetic_grasp_dataset",
    "task_one_hot",
    "two_k_rule",
    "unpack_grasp_record",
]
