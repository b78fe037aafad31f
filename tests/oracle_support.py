"""The independent implementations the oracle tests hold the analysis to: scikit-learn's PCA
(the ``dev`` extra) and the sign convention it leaves free."""

from __future__ import annotations

import numpy as np
from sklearn.decomposition import PCA


def sklearn_pca(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sklearn's explained variance ratios of the first two components and the projection."""
    pca = PCA(n_components=2, svd_solver="full").fit(x)
    return pca.explained_variance_ratio_, pca.transform(x)


def same_up_to_sign(a: np.ndarray, b: np.ndarray, atol: float) -> None:
    """Each column of ``a`` equals ``b``'s or its negative (a component's sign is free)."""
    for j in range(a.shape[1]):
        sign = np.sign(a[:, j] @ b[:, j]) or 1.0
        np.testing.assert_allclose(a[:, j], sign * b[:, j], atol=atol)
