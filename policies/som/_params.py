"""scikit-learn's estimator convention: constructor arguments stored unchanged, by their names."""

from __future__ import annotations

from typing import Any


def store_params(estimator: Any, arguments: dict[str, Any]) -> None:
    """Set ``estimator.<name> = value`` for every constructor argument in ``arguments``.

    Call it first in ``__init__`` as ``store_params(self, locals())``: the hyperparameters are kept
    exactly as given (validation happens in ``fit``), which is what ``get_params``,
    ``set_params`` and ``sklearn.base.clone`` rely on.
    """
    for name, value in arguments.items():
        if name != "self" and not name.startswith("__"):
            setattr(estimator, name, value)
