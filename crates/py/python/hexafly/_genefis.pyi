from typing import Any, Dict, Optional

import numpy as np
import numpy.typing as npt

class Genefis:
    """GENEFIS, the evolving fuzzy regressor, with scikit-learn's conventions."""

    n_features_in_: int
    n_rules_: int
    peak_rules_: int
    counts_: Dict[str, int]
    prequential_: npt.NDArray[np.float64]
    def __init__(
        self,
        r_max: int = 32,
        growth: str = "novelty",
        coverage: float = 1.5,
        g: float = 0.1,
        pruning: str = "utility",
        k_e: Optional[float] = None,
        sigma0: float = 0.5,
        resolution: float = 0.15,
        extrapolation: float = 4.0,
        sigma_min: float = 1e-3,
        epsilon: float = 0.5,
        n_min: int = 20,
        v_max: Optional[float] = None,
        v_min: Optional[float] = None,
        error_window: int = 0,
        utility_window: int = 1000,
        psi0: float = 1e5,
        decay: float = 0.0,
        min_firing: float = 1e-6,
        forgetting: float = 1.0,
        drift_ratio: float = 3.0,
        drift_fast: float = 16.0,
        drift_slow: float = 256.0,
        drift_memory: float = 2.0,
    ) -> None: ...
    def fit(self, X: Any, y: Any) -> "Genefis": ...
    def partial_fit(self, X: Any, y: Any) -> "Genefis": ...
    def predict(self, X: Any) -> npt.NDArray[np.float64]: ...
    def score(self, X: Any, y: Any, sample_weight: Any = None) -> float: ...
    def get_params(self, deep: bool = True) -> Dict[str, Any]: ...
    def set_params(self, **params: Any) -> "Genefis": ...
