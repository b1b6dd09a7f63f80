"""Kernel support vector regression of a push score from contact features (ch. 4.1.3, 4.2.3), and its model file.

The kernel is the exponentiated chi-squared kernel (eq. 18), K = exp(-gamma sum_k (a_k - b_k)^2 / (a_k + b_k)),
on the local and the global histogram separately, mixed as K = w K_global + (1 - w) K_local (`chi2_exp_kernel`:
a closed form for the binarised histograms, scikit-learn's ``chi2_kernel`` for any others). The regression is scikit-learn's epsilon-SVR on the precomputed kernel, fitted
to the log of the score (`workers.learners.contact.scores.log_target`); a prediction is exp of
f(z) = sum_i alpha_i K(z, z_i) + b (eq. 15) over the support vectors.

`KernelParams` holds the thesis's values per push kind (`THESIS_PARAMS`). A model file (`ContactModel.save`) is a
NumPy ``.npz`` read without pickle: the support vectors' features, their coefficients and the offset, and a JSON
document (format version, push kind, kernel and feature parameters, feature version, the data it was trained on,
the git commit). `ContactModel.load` refuses a file of another format or feature version, and, given the
parameters a caller expects, one built with others, naming each difference (`ModelMismatch`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import zipfile
from pathlib import Path

import msgspec
import numpy as np
from sklearn.metrics.pairwise import chi2_kernel
from sklearn.svm import SVR

from schemas.learning import PUSH_KINDS, ROTATE, STRAIGHT
from workers.learners.contact.features import FEATURE_VERSION, FeatureParams

MODEL_FORMAT = "pushlab.contact_model"
MODEL_FORMAT_VERSION = 1


class ModelError(ValueError):
    """A model file that cannot be read (missing, corrupt, another format), or a fit that cannot be made."""


class ModelMismatch(ModelError):
    """A model built with other parameters or another feature version than the caller's; the message names each
    difference."""


class KernelParams(msgspec.Struct, kw_only=True, frozen=True):
    """The kernel's and the SVR's parameters (ch. 4.2.3).

    Attributes:
        gamma_local: Width of the local histogram's chi-squared kernel.
        gamma_global: Width of the global one's.
        global_weight: w, the global kernel's share (the local one's is 1 - w).
        epsilon: The SVR's insensitive-loss width (log-score units).
        C: The SVR's regularisation constant.
    """

    gamma_local: float
    gamma_global: float
    global_weight: float
    epsilon: float
    C: float


THESIS_PARAMS = {
    STRAIGHT: KernelParams(gamma_local=2.5, gamma_global=2.0, global_weight=0.7, epsilon=0.3, C=2.0),
    ROTATE: KernelParams(gamma_local=0.05, gamma_global=2.5, global_weight=0.7, epsilon=0.2, C=1.0),
}


def _binary_counts(rows: np.ndarray) -> np.ndarray | None:
    """The non-empty cell count of each row when every row is a binarised, L1-normalised histogram (each non-empty
    cell holds 1 / count), else None."""
    counts = np.count_nonzero(rows, axis=1)
    expected = np.divide(1.0, counts, out=np.zeros(len(rows)), where=counts > 0)
    if rows.size == 0 or np.abs(rows - (rows > 0) * expected[:, None]).max() <= 1e-12 + 1e-9 * expected.max():
        return counts.astype(float)
    return None


class Histograms:
    """Histogram rows with what the closed-form chi-squared needs of them, computed once (a model's support vectors
    are prepared when it is made, not at every query).

    Attributes:
        rows: (n, k) the histograms.
        counts: (n,) each row's non-empty cells when every row is binarised and normalised, else None.
        occupied: (n, k) 1.0 where a cell is non-empty (with ``counts`` only).
        bits: (n,) the non-empty cells as the bits of one integer (with ``counts``, and k of at most 64), else None:
            the cells two rows share are then the bits their AND sets, counted at once (`shared_cells`).
    """

    def __init__(self, rows: np.ndarray) -> None:
        self.rows = np.asarray(rows, dtype=float)
        self.counts = _binary_counts(self.rows)
        self.occupied = (self.rows > 0).astype(float) if self.counts is not None else None
        self.bits = None
        if self.counts is not None and self.rows.shape[1] <= 64:
            packed = np.zeros((len(self.rows), 8), dtype=np.uint8)
            packed[:, :(self.rows.shape[1] + 7) // 8] = np.packbits(self.rows > 0, axis=1, bitorder="little")
            self.bits = packed.view(np.uint64).ravel()
        self._tables: tuple[np.ndarray, np.ndarray] | None = None

    def take(self, index: np.ndarray) -> "Histograms":
        """These rows at ``index``, with what was computed of them (no second check of the rows)."""
        taken = Histograms.__new__(Histograms)
        taken.rows = self.rows[index]
        taken.counts, taken.occupied, taken.bits = (None if value is None else value[index]
                                                    for value in (self.counts, self.occupied, self.bits))
        taken._tables = None
        return taken

    def shared_cells(self, other: "Histograms") -> np.ndarray:
        """(n, len(other)) how many non-empty cells each row shares with each of ``other``'s (both with ``counts``):
        a popcount of the rows' bits where both have them, else a matrix product of the occupancies (the same
        integers, exactly)."""
        if self.bits is not None and other.bits is not None:
            return np.bitwise_count(self.bits[:, None] & other.bits[None, :]).astype(float)
        return self.occupied @ other.occupied.T

    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """(constant, slope), each (k + 1, n): chi2 between a row with p non-empty cells and row j of these is
        constant[p, j] - s * slope[p, j], s their shared cells (see `chi2_exp_kernel`). Rows of counts: every p
        from 0 to k."""
        if self._tables is None:
            p = np.arange(self.rows.shape[1] + 1, dtype=float)[:, None]
            q = self.counts[None, :]
            safe_p, safe_q = np.where(p > 0, p, 1.0), np.where(q > 0, q, 1.0)
            slope = 1 / safe_p + 1 / safe_q - (safe_q - safe_p) ** 2 / (safe_p * safe_q * (safe_p + safe_q))
            # an empty histogram shares nothing: chi2 is 1 against a non-empty one (its own sum), 0 against an empty
            constant = np.where((p == 0) | (q == 0), np.logical_xor(p == 0, q == 0).astype(float), 2.0)
            self._tables = (constant, np.where((p == 0) | (q == 0), 0.0, slope))
        return self._tables


def chi2_exp_kernel(a: np.ndarray | Histograms, b: np.ndarray | Histograms, gamma: float) -> np.ndarray:
    """exp(-gamma chi2(a_i, b_j)) (eq. 18), chi2 = sum_k (a_k - b_k)^2 / (a_k + b_k), for histogram rows (arrays, or
    `Histograms` prepared once).

    The features are binarised, normalised histograms: a row with p non-empty cells holds 1/p in each. Between such
    rows chi2 has a closed form in the shared cells s (one matrix product): (p - s)/p + (q - s)/q + s (q - p)^2 /
    (p q (p + q)) = 2 - s (1/p + 1/q - (q - p)^2 / (p q (p + q))), whose constant and slope depend on the counts
    alone and are looked up (`Histograms.tables`). Other rows go through scikit-learn's ``chi2_kernel``, which gives
    the same values (tested) in a few times the time (the learner's score query computes 200 such rows against
    every support vector).
    """
    a = a if isinstance(a, Histograms) else Histograms(a)
    b = b if isinstance(b, Histograms) else Histograms(b)
    if a.counts is None or b.counts is None:
        return chi2_kernel(a.rows, b.rows, gamma=gamma)
    constant, slope = b.tables()
    p = a.counts.astype(int)
    chi2 = constant[p] - a.shared_cells(b) * slope[p]
    return np.exp(-gamma * chi2)


def _kernel_times(a: Histograms, b: Histograms, gamma: float, weights: np.ndarray) -> np.ndarray:
    """`chi2_exp_kernel` (a, b) @ ``weights``, computed once per distinct row of ``a`` where its rows are binarised
    histograms (rows with the same bits have the same kernel row: the closed form reads only the bits)."""
    if a.bits is None or b.counts is None:
        return chi2_exp_kernel(a, b, gamma) @ weights
    distinct, first, back = np.unique(a.bits, return_index=True, return_inverse=True)
    if len(distinct) == len(a.bits):
        return chi2_exp_kernel(a, b, gamma) @ weights
    return (chi2_exp_kernel(a.take(first), b, gamma) @ weights)[back.ravel()]


def split_histograms(features: np.ndarray, params: FeatureParams) -> tuple[Histograms, Histograms]:
    """The local and the global histograms of feature rows, prepared for `chi2_exp_kernel`."""
    features = np.asarray(features, dtype=float)
    return Histograms(features[:, :params.local_length]), Histograms(features[:, params.local_length:])


def kernel_matrix(a: np.ndarray, b: np.ndarray | tuple[Histograms, Histograms], kernel: KernelParams,
                  features: FeatureParams) -> np.ndarray:
    """(len(a), len(b)) K = w exp(-gamma_g chi2_global) + (1 - w) exp(-gamma_l chi2_local) (eq. 18); ``b`` may
    come prepared (`split_histograms`)."""
    a_local, a_global = split_histograms(a, features)
    b_local, b_global = b if isinstance(b, tuple) else split_histograms(b, features)
    local = chi2_exp_kernel(a_local, b_local, kernel.gamma_local)
    global_ = chi2_exp_kernel(a_global, b_global, kernel.gamma_global)
    return kernel.global_weight * global_ + (1 - kernel.global_weight) * local


class ContactModel:
    """A trained score regressor of one push kind.

    Attributes:
        kind: ``straight`` or ``rotate``.
        kernel: Its `KernelParams`.
        features: The `FeatureParams` its inputs were computed with.
        support: (n_sv, d) the support vectors' features.
        coefficients: (n_sv,) their dual coefficients alpha_i.
        intercept: b.
        metadata: What it was trained on and how (``examples``, ``objects``, ``sources``, ``commit`` ...).
    """

    def __init__(self, kind: str, kernel: KernelParams, features: FeatureParams, support: np.ndarray,
                 coefficients: np.ndarray, intercept: float, metadata: dict | None = None) -> None:
        if kind not in PUSH_KINDS:
            raise ModelError(f"unknown push kind {kind!r}; known: {', '.join(PUSH_KINDS)}")
        self.kind, self.kernel, self.features = kind, kernel, features
        self.support = np.array(support, dtype=float).reshape(-1, features.length)
        self.coefficients = np.array(coefficients, dtype=float).ravel()
        for array in (self.support, self.coefficients):
            array.flags.writeable = False  # a model does not change once made: its `version` is computed once
        self.intercept = float(intercept)
        self.metadata = dict(metadata or {})
        self._support = split_histograms(self.support, features)

    @classmethod
    def fit(cls, kind: str, features: np.ndarray, targets: np.ndarray, kernel: KernelParams | None = None,
            feature_params: FeatureParams = FeatureParams(), metadata: dict | None = None) -> "ContactModel":
        """Fits the SVR to ``targets`` (log scores) of ``features`` ((n, d)) with ``kernel`` (default: the
        thesis's for ``kind``).

        Raises:
            ModelError: fewer than 2 examples, or features and targets that do not match or are not finite.
        """
        kernel = kernel or THESIS_PARAMS[kind]
        features, targets = np.asarray(features, dtype=float), np.asarray(targets, dtype=float).ravel()
        if len(features) < 2 or len(features) != len(targets) or features.shape[1:] != (feature_params.length,):
            raise ModelError(f"{len(features)} feature rows of {features.shape[1:]} for {len(targets)} targets: "
                             f"need at least 2 rows of ({feature_params.length},), one per target")
        if not (np.all(np.isfinite(features)) and np.all(np.isfinite(targets))):
            raise ModelError("features and targets must be finite")
        svr = SVR(kernel="precomputed", C=kernel.C, epsilon=kernel.epsilon)
        svr.fit(kernel_matrix(features, features, kernel, feature_params), targets)
        return cls(kind, kernel, feature_params, features[svr.support_], svr.dual_coef_[0], svr.intercept_[0],
                   {"examples": int(len(features)), **(metadata or {})})

    def predict_log(self, features: np.ndarray) -> np.ndarray:
        """f(z) (eq. 15): the predicted log score of each row of ``features``.

        As w (K_global alpha) + (1 - w) (K_local alpha) + b, each half on the distinct histograms only: neighbouring
        contacts often share a binarised histogram (of a box's 200 outline points, 68 distinct local and 46 distinct
        global ones), and the (rows x support vectors) kernel is the query's costliest array."""
        features = np.asarray(features, dtype=float).reshape(-1, self.features.length)
        local, global_ = split_histograms(features, self.features)
        support_local, support_global = self._support
        w = self.kernel.global_weight
        return (w * _kernel_times(global_, support_global, self.kernel.gamma_global, self.coefficients)
                + (1 - w) * _kernel_times(local, support_local, self.kernel.gamma_local, self.coefficients)
                + self.intercept)

    def predict(self, features: np.ndarray) -> np.ndarray:
        """The predicted score (exp of the log score) of each row of ``features``."""
        return np.exp(self.predict_log(features))

    @functools.cached_property
    def version(self) -> str:
        """``<kind>-<12 hex digits>``: a digest of the arrays and parameters (the same model, the same version)."""
        digest = hashlib.sha256()
        for array in (self.support, self.coefficients, np.array([self.intercept])):
            digest.update(np.ascontiguousarray(array, dtype=np.float64).tobytes())
        digest.update(msgspec.json.encode([self.kind, self.kernel, self.features, FEATURE_VERSION]))
        return f"{self.kind}-{digest.hexdigest()[:12]}"

    def document(self) -> dict:
        """The model file's JSON document."""
        return {"format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION, "kind": self.kind,
                "feature_version": FEATURE_VERSION, "kernel": msgspec.to_builtins(self.kernel),
                "features": msgspec.to_builtins(self.features), "version": self.version, **self.metadata}

    def save(self, path: str | Path) -> Path:
        """Writes the model file (``.npz``) and returns its path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as handle:
            np.savez_compressed(handle, support=self.support, coefficients=self.coefficients,
                                intercept=np.array([self.intercept]),
                                document=np.array(json.dumps(self.document(), sort_keys=True)))
        return path

    @classmethod
    def load(cls, path: str | Path, kernel: KernelParams | None = None,
             features: FeatureParams | None = None) -> "ContactModel":
        """Reads a model file; with ``kernel`` or ``features``, refuses one built with other values.

        Raises:
            ModelError: no such file, not a model file, another format version.
            ModelMismatch: another feature version, or parameters other than ``kernel`` / ``features``.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as arrays:
                document = json.loads(str(arrays["document"]))
                support, coefficients = arrays["support"], arrays["coefficients"]
                intercept = float(arrays["intercept"][0])
        except FileNotFoundError:
            raise ModelError(f"{path}: no such model file") from None
        except (OSError, KeyError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as error:
            raise ModelError(f"{path}: not a contact model file ({error})") from None
        if document.get("format") != MODEL_FORMAT or document.get("format_version") != MODEL_FORMAT_VERSION:
            raise ModelError(f"{path}: format {document.get('format')!r} version {document.get('format_version')!r}, "
                             f"this pushlab reads {MODEL_FORMAT!r} version {MODEL_FORMAT_VERSION}")
        if document.get("feature_version") != FEATURE_VERSION:
            raise ModelMismatch(f"{path}: built with feature version {document.get('feature_version')}, this "
                                f"pushlab computes version {FEATURE_VERSION}: rebuild it (pushlab learn contact)")
        try:
            file_kernel = msgspec.convert(document["kernel"], KernelParams)
            file_features = msgspec.convert(document["features"], FeatureParams)
        except (KeyError, msgspec.ValidationError) as error:
            raise ModelError(f"{path}: bad parameters ({error})") from None
        differences = _differences(file_kernel, kernel) + _differences(file_features, features)
        if differences:
            raise ModelMismatch(f"{path} was built with other parameters than this learner's: "
                                + "; ".join(differences))
        metadata = {k: v for k, v in document.items()
                    if k not in ("format", "format_version", "kind", "feature_version", "kernel", "features",
                                 "version")}
        model = cls(document["kind"], file_kernel, file_features, support, coefficients, intercept, metadata)
        if document.get("version") not in (None, model.version):
            raise ModelError(f"{path}: its arrays do not match its recorded version {document['version']} "
                             "(a damaged file)")
        return model


def _differences(ours, expected) -> list[str]:
    """``field: file value, expected value`` for each field where the two structs differ (none for no
    expectation)."""
    if expected is None:
        return []
    ours_d, expected_d = msgspec.to_builtins(ours), msgspec.to_builtins(expected)
    return [f"{name} {ours_d[name]!r} in the file, {expected_d[name]!r} here" for name in ours_d
            if ours_d[name] != expected_d[name]]


__all__ = ["ContactModel", "KernelParams", "MODEL_FORMAT", "ModelError", "ModelMismatch", "THESIS_PARAMS",
           "chi2_exp_kernel", "kernel_matrix"]
