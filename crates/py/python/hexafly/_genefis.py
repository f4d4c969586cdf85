"""GENEFIS as a scikit-learn style online regressor."""

from __future__ import annotations

import threading
from typing import Any, Dict, Optional

import numpy as np

from . import _hexafly
from ._scenario import to_json

# Guards the lazy creation of each model's own lock.
_GUARD = threading.Lock()

try:
    from sklearn.base import BaseEstimator, RegressorMixin

    _SKLEARN = True
    try:
        from sklearn.utils.validation import validate_data as _VALIDATE  # scikit-learn >= 1.6
    except ImportError:  # pragma: no cover

        def _VALIDATE(est, *args, **kw):  # type: ignore[no-redef]
            return est._validate_data(*args, **kw)

except ImportError:  # pragma: no cover - scikit-learn is optional
    _SKLEARN = False
    _VALIDATE = None

    class BaseEstimator:  # type: ignore[no-redef]
        """get_params/set_params without scikit-learn."""

        def get_params(self, deep: bool = True) -> Dict[str, Any]:
            return {k: getattr(self, k) for k in _PARAMS}

        def set_params(self, **params: Any) -> "BaseEstimator":
            for k, v in params.items():
                if k not in _PARAMS:
                    raise ValueError(f"{k} is not a parameter (parameters: {', '.join(_PARAMS)})")
                setattr(self, k, v)
            return self

    class RegressorMixin:  # type: ignore[no-redef]
        def score(self, X: Any, y: Any) -> float:
            y = np.asarray(y, dtype=float)
            p = self.predict(X)
            return 1.0 - float(((y - p) ** 2).sum() / ((y - y.mean()) ** 2).sum())


#: The constructor's parameters, in order; each is a field of the Rust
#: `GenefisParams` or `FwgrlsParams`, validated there.
_PARAMS = (
    "r_max", "growth", "coverage", "g", "pruning", "k_e", "sigma0", "resolution", "extrapolation",
    "sigma_min", "epsilon", "n_min", "v_max", "v_min", "error_window", "utility_window",
    "input_weighting", "psi0", "decay", "min_firing", "forgetting", "drift_ratio", "drift_fast", "drift_slow", "drift_memory",
    "refit_every", "refit_window", "linear_stack", "fresh_layout",
)


def _check_array(X: Any, name: str = "X") -> np.ndarray:
    a = np.asarray(X)
    if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
        try:
            a = a.astype(np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name} should hold numbers: {e}") from None
    return np.ascontiguousarray(a, dtype=np.float64)


class Genefis(RegressorMixin, BaseEstimator):
    """GENEFIS, the evolving Takagi–Sugeno fuzzy system, as an online regressor.

    The rule base starts empty and grows, merges, replaces and prunes rules
    as the data arrive; consequents learn by fuzzily weighted recursive
    least squares. Input ranges are learned online, and when a range grows
    the model is re-mapped exactly, so no rule moves. The defaults are the
    one regression parameter set of ``hexafly learn`` (no per-data-set
    tuning); predictions equal ``hexafly learn``'s on the same data.

    ``fit(X, y)`` learns the rows in one pass from an empty model;
    ``partial_fit(X, y)`` continues learning (one sample or a batch; the
    whole batch is learned in Rust); ``predict(X)`` predicts with the model
    frozen. Fitted attributes: ``n_features_in_``, ``n_rules_``,
    ``peak_rules_``, ``counts_``, ``stack_weight_``, ``input_relevance_``, ``warnings_`` (what the learner says about
    the fit: a rule base that stopped growing while its error stays high,
    too few samples per consequent parameter, no better than the mean or
    than an online linear least-squares fit; the same as ``hexafly
    learn``'s; empty when nothing is wrong).

    ``refit_every=N`` (opt-in; 0, off, by default) refits all consequents
    jointly by least squares every N samples over the last
    ``refit_window``: slower (about 2–6× on the suite), often more accurate;
    ``counts_`` then holds ``refits`` and ``refit_changes``.

    The output is ``l + w (r - l)``: ``r`` the rule base's prediction,
    ``l`` an online linear least-squares fit's, and the weight ``w`` in
    [0, 1] (``stack_weight_``) fitted on their recent prequential
    predictions. Where the rule base does not beat the linear fit (many
    inputs, small data) the output follows the linear fit;
    ``linear_stack=False`` gives the rule base alone. The linear fit
    watches its own errors for a change of the function and then forgets
    its past (``counts_["linear_changes"]``). At each such change a fresh
    rule base starts learning beside the old one, and replaces it once its
    recent error is the lower (``counts_["rule_bases_replaced"]``; the
    structure counts are then the new rule base's).

    Each input's premise weight includes its relevance
    (``input_relevance_``, in [0.02, 1]): from the linear fit's residuals,
    whether the target bends along the input. An input that enters the
    target linearly, or not at all, falls towards 0.02, and the rules stop
    partitioning it (after about 1,100 samples; all 1 before). The rules
    were laid out with every input weighed fully until then, so a fresh
    rule base starts at that first verdict and replaces the old one on the
    same terms as after a change (``fresh_layout=False``: none).

    Every parameter is documented in the Rust crate ``genefis``
    (``GenefisParams``, ``FwgrlsParams``, ``Regressor::with_global_refit``)
    and in ``docs/learner.md``.
    """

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
        input_weighting: bool = True,
        psi0: float = 1e5,
        decay: float = 0.0,
        min_firing: float = 1e-6,
        forgetting: float = 1.0,
        drift_ratio: float = 3.0,
        drift_fast: float = 16.0,
        drift_slow: float = 256.0,
        drift_memory: float = 2.0,
        refit_every: int = 0,
        refit_window: int = 3000,
        linear_stack: bool = True,
        fresh_layout: bool = True,
    ) -> None:
        self.r_max = r_max
        self.growth = growth
        self.coverage = coverage
        self.g = g
        self.pruning = pruning
        self.k_e = k_e
        self.sigma0 = sigma0
        self.resolution = resolution
        self.extrapolation = extrapolation
        self.sigma_min = sigma_min
        self.epsilon = epsilon
        self.n_min = n_min
        self.v_max = v_max
        self.v_min = v_min
        self.error_window = error_window
        self.utility_window = utility_window
        self.input_weighting = input_weighting
        self.psi0 = psi0
        self.decay = decay
        self.min_firing = min_firing
        self.forgetting = forgetting
        self.drift_ratio = drift_ratio
        self.drift_fast = drift_fast
        self.drift_slow = drift_slow
        self.drift_memory = drift_memory
        self.refit_every = refit_every
        self.refit_window = refit_window
        self.linear_stack = linear_stack
        self.fresh_layout = fresh_layout

    # -- helpers

    def _params_json(self) -> str:
        def plain(v: Any) -> Any:
            if isinstance(v, np.bool_):
                return bool(v)
            if isinstance(v, (np.integer,)):
                return int(v)
            if isinstance(v, (np.floating,)):
                return float(v)
            return v

        return to_json({k: plain(getattr(self, k)) for k in _PARAMS}, f"{type(self).__name__} parameters")

    def _lock(self) -> "threading.RLock":
        """This model's lock: a call that learns or predicts holds it, so that
        threads sharing one model take turns (the Rust calls release the GIL,
        and two at once would otherwise meet as "Already borrowed")."""
        lock = self.__dict__.get("_calls")
        if lock is None:
            with _GUARD:
                lock = self.__dict__.setdefault("_calls", threading.RLock())
        return lock

    def _validate(self, X: Any, y: Any = None, reset: bool = False, one_sample: bool = False):
        if one_sample and np.ndim(X) == 1 and y is not None and np.ndim(y) == 0:
            X, y = np.asarray(X).reshape(1, -1), np.asarray([y])
        if _VALIDATE is not None:
            # scikit-learn's own checks and messages (sparse, complex and
            # object inputs, 1-D X, y as a column, feature counts).
            if y is None:
                X = _VALIDATE(self, X, reset=reset, dtype=np.float64)
                return np.ascontiguousarray(X), None
            X, y = _VALIDATE(self, X, y, reset=reset, dtype=np.float64, y_numeric=True)
            return np.ascontiguousarray(X), np.ascontiguousarray(y, dtype=np.float64)
        X = _check_array(X)
        if X.ndim != 2:
            raise ValueError(f"Expected 2D array, got {X.ndim}D array instead: reshape your data")
        if X.shape[0] == 0:
            raise ValueError(f"Found array with 0 sample(s) (shape={X.shape}) while a minimum of 1 is required.")
        if X.shape[1] == 0:
            raise ValueError(f"Found array with 0 feature(s) (shape={X.shape}) while a minimum of 1 is required.")
        if not np.isfinite(X).all():
            raise ValueError("Input X contains NaN or infinity.")
        if not reset and hasattr(self, "n_features_in_") and X.shape[1] != self.n_features_in_:
            raise ValueError(
                f"X has {X.shape[1]} features, but {type(self).__name__} is expecting "
                f"{self.n_features_in_} features as input."
            )
        if y is None:
            return X, None
        y = _check_array(y, "y")
        if y.ndim == 2 and y.shape[1] == 1:
            y = y.ravel()
        y = np.atleast_1d(y)
        if y.ndim != 1:
            raise ValueError(f"y should be 1-D, but has shape {y.shape}")
        if y.shape[0] != X.shape[0]:
            raise ValueError(f"Found input variables with inconsistent numbers of samples: [{X.shape[0]}, {y.shape[0]}]")
        if not np.isfinite(y).all():
            raise ValueError("Input y contains NaN or infinity.")
        return X, y

    def _after_learning(self) -> None:
        self.n_samples_seen_ = self._core.n_samples_seen
        self.n_rules_ = self._core.n_rules
        self.peak_rules_ = self._core.peak_rules
        self.counts_ = self._core.counts()
        self.stack_weight_ = self._core.stack_weight
        self.input_relevance_ = np.asarray(self._core.input_relevance)

    @property
    def warnings_(self) -> list:
        """What the learner says about the fit so far (computed when read,
        so that learning one sample at a time pays nothing for it)."""
        if not hasattr(self, "_core"):
            raise AttributeError("warnings_ is set by fit or partial_fit")
        with self._lock():
            return self._core.warnings()

    # -- the estimator

    def fit(self, X: Any, y: Any) -> "Genefis":
        """Learn the rows of X (n_samples × n_features) with targets y in one
        pass from an empty rule base."""
        if y is None:
            raise ValueError(f"{type(self).__name__} requires y to be passed, but the target y is None")
        with self._lock():
            X, y = self._validate(X, y, reset=True)
            self._core = _hexafly.GenefisCore(X.shape[1], self._params_json())
            self.n_features_in_ = X.shape[1]
            self.prequential_ = self._core.partial_fit(X, y)
            self._after_learning()
        return self

    def partial_fit(self, X: Any, y: Any) -> "Genefis":
        """Continue learning: one sample (X of shape (n_features,), y a number)
        or a batch, in order, each predicted before it is learned."""
        if y is None:
            raise ValueError(f"{type(self).__name__} requires y to be passed, but the target y is None")
        with self._lock():
            first = not hasattr(self, "_core")
            X, y = self._validate(X, y, reset=first, one_sample=True)
            if first:
                self._core = _hexafly.GenefisCore(X.shape[1], self._params_json())
                self.n_features_in_ = X.shape[1]
            self.prequential_ = self._core.partial_fit(X, y)
            self._after_learning()
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Predict every row of X with the model frozen."""
        if not hasattr(self, "_core") or not hasattr(self, "n_features_in_"):
            try:
                from sklearn.exceptions import NotFittedError
            except ImportError:  # pragma: no cover
                NotFittedError = AttributeError  # type: ignore[misc,assignment]
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet. Call 'fit' with appropriate arguments before using this estimator."
            )
        X, _ = self._validate(X)
        with self._lock():
            return self._core.predict(X)

    # -- pickling through the model's snapshot

    def __getstate__(self) -> Dict[str, Any]:
        state = super().__getstate__() if _SKLEARN else dict(self.__dict__)
        state = dict(state)
        state.pop("_calls", None)
        core = state.pop("_core", None)
        if core is not None:
            with self._lock():
                state["_snapshot"] = core.snapshot()
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        state = dict(state)
        snap = state.pop("_snapshot", None)
        if _SKLEARN:
            super().__setstate__(state)
        else:
            self.__dict__.update(state)
        if snap is not None:
            self._core = _hexafly.GenefisCore.restore(snap)

    def __sklearn_tags__(self):  # scikit-learn ≥ 1.6
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = False
        return tags
