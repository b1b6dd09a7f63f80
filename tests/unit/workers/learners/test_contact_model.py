"""The chi-squared kernel SVR and its model file: the same predictions as scikit-learn's, safe files, refusals."""

import json
import zipfile

import numpy as np
import pytest
from sklearn.svm import SVR

from workers.learners.contact.features import FeatureParams
from workers.learners.contact.model import (THESIS_PARAMS, ContactModel, KernelParams, ModelError, ModelMismatch,
                                            kernel_matrix)

FEATURES = FeatureParams()


def _histograms(rng, n):
    """n rows of two binarised, normalised histograms (36 + 60), as the features are."""
    rows = (rng.random((n, 96)) > 0.7).astype(float)
    rows[:, 0] = rows[:, 36] = 1.0  # no empty histogram
    rows[:, :36] /= rows[:, :36].sum(axis=1, keepdims=True)
    rows[:, 36:] /= rows[:, 36:].sum(axis=1, keepdims=True)
    return rows


def test_the_kernel_is_eq_18_mixed():
    rng = np.random.default_rng(1)
    a, b = _histograms(rng, 3), _histograms(rng, 4)
    kernel = THESIS_PARAMS["straight"]
    by_hand = np.zeros((3, 4))
    for i in range(3):
        for j in range(4):
            def chi2(x, y):
                total = x + y
                return np.sum(np.where(total > 0, (x - y) ** 2 / np.where(total > 0, total, 1), 0.0))
            local = np.exp(-kernel.gamma_local * chi2(a[i, :36], b[j, :36]))
            global_ = np.exp(-kernel.gamma_global * chi2(a[i, 36:], b[j, 36:]))
            by_hand[i, j] = kernel.global_weight * global_ + (1 - kernel.global_weight) * local
    assert np.allclose(kernel_matrix(a, b, kernel, FEATURES), by_hand)


def _scikit_learns(kind: str, x: np.ndarray, y: np.ndarray, test: np.ndarray) -> np.ndarray:
    """scikit-learn's SVR with the thesis's ``kind`` parameters, fitted to ``x``, ``y`` on the kernel: its
    predictions for ``test``."""
    params = THESIS_PARAMS[kind]
    reference = SVR(kernel="precomputed", C=params.C, epsilon=params.epsilon).fit(
        kernel_matrix(x, x, params, FEATURES), y)
    return reference.predict(kernel_matrix(test, x, params, FEATURES))


def test_predictions_from_the_support_vectors_are_scikit_learns():
    rng = np.random.default_rng(2)
    x, y = _histograms(rng, 60), rng.normal(size=60)
    model = ContactModel.fit("straight", x, y)
    test = _histograms(rng, 10)
    expected = _scikit_learns("straight", x, y, test)
    assert np.allclose(model.predict_log(test), expected)
    assert np.allclose(model.predict(test), np.exp(expected))
    assert 0 < len(model.support) <= 60


def test_rows_sharing_a_histogram_are_predicted_as_scikit_learn_predicts_them():
    """The prediction computes each half's kernel once per distinct histogram; rows that share one half (as
    neighbouring contacts do) and rows repeated whole get scikit-learn's predictions all the same, in their order."""
    rng = np.random.default_rng(9)
    x, y = _histograms(rng, 60), rng.normal(size=60)
    model = ContactModel.fit("rotate", x, y)
    distinct = _histograms(rng, 6)
    test = distinct[[0, 3, 0, 5, 3, 1, 0]].copy()
    test[1, :36] = distinct[2, :36]  # row 1: row 2's local half with row 3's global half
    expected = _scikit_learns("rotate", x, y, test)
    assert np.allclose(model.predict_log(test), expected, rtol=0, atol=1e-12)
    assert model.predict_log(test)[0] == model.predict_log(test)[2] == model.predict_log(test)[6]


def test_a_model_is_not_changed_under_its_version():
    rng = np.random.default_rng(10)
    model = ContactModel.fit("straight", _histograms(rng, 20), rng.normal(size=20))
    version = model.version
    for array in (model.support, model.coefficients):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0.5
    assert model.version == version


def test_a_model_file_round_trips_without_pickle(tmp_path):
    rng = np.random.default_rng(3)
    model = ContactModel.fit("rotate", _histograms(rng, 30), rng.normal(size=30), metadata={"objects": ["a"]})
    path = model.save(tmp_path / "rotate.npz")
    with np.load(path, allow_pickle=False) as arrays:  # plain arrays and one JSON string
        assert set(arrays.files) == {"support", "coefficients", "intercept", "document"}
        document = json.loads(str(arrays["document"]))
    assert document["kind"] == "rotate" and document["objects"] == ["a"] and document["version"] == model.version
    loaded = ContactModel.load(path)
    assert loaded.version == model.version and loaded.metadata["objects"] == ["a"]
    test = _histograms(rng, 5)
    assert np.array_equal(loaded.predict(test), model.predict(test))


def test_a_model_from_other_parameters_is_refused_naming_the_difference(tmp_path):
    rng = np.random.default_rng(4)
    path = ContactModel.fit("straight", _histograms(rng, 20), rng.normal(size=20)).save(tmp_path / "m.npz")
    other_kernel = KernelParams(gamma_local=1.0, gamma_global=2.0, global_weight=0.7, epsilon=0.3, C=2.0)
    with pytest.raises(ModelMismatch, match=r"gamma_local 2\.5 in the file, 1\.0 here"):
        ContactModel.load(path, kernel=other_kernel)
    with pytest.raises(ModelMismatch, match=r"global_max_radius_m 0\.5 in the file, 0\.4 here"):
        ContactModel.load(path, features=FeatureParams(global_max_radius_m=0.4))
    ContactModel.load(path, kernel=THESIS_PARAMS["straight"], features=FEATURES)  # the same: accepted


def test_another_feature_version_or_a_damaged_file_is_refused(tmp_path):
    rng = np.random.default_rng(5)
    model = ContactModel.fit("straight", _histograms(rng, 20), rng.normal(size=20))
    path = model.save(tmp_path / "m.npz")
    document = model.document()
    arrays = dict(np.load(path, allow_pickle=False))
    arrays["document"] = np.array(json.dumps({**document, "feature_version": 0}))
    np.savez(tmp_path / "old.npz", **arrays)
    with pytest.raises(ModelMismatch, match="feature version 0"):
        ContactModel.load(tmp_path / "old.npz")
    arrays["document"] = np.array(json.dumps(document))
    arrays["coefficients"] = arrays["coefficients"] * 2
    np.savez(tmp_path / "changed.npz", **arrays)
    with pytest.raises(ModelError, match="damaged"):
        ContactModel.load(tmp_path / "changed.npz")
    (tmp_path / "cut.npz").write_bytes(path.read_bytes()[:200])
    with pytest.raises(ModelError, match="not a contact model file"):
        ContactModel.load(tmp_path / "cut.npz")
    with zipfile.ZipFile(tmp_path / "other.npz", "w") as archive:
        archive.writestr("x.npy", b"nonsense")
    with pytest.raises(ModelError, match="not a contact model file"):
        ContactModel.load(tmp_path / "other.npz")
    with pytest.raises(ModelError, match="no such model file"):
        ContactModel.load(tmp_path / "missing.npz")


def test_fits_are_refused_without_enough_good_examples():
    with pytest.raises(ModelError, match="at least 2"):
        ContactModel.fit("straight", np.zeros((1, 96)), [0.0])
    with pytest.raises(ModelError, match="finite"):
        ContactModel.fit("straight", np.full((3, 96), np.nan), [0.0, 1.0, 2.0])
    with pytest.raises(ModelError, match="unknown push kind"):
        ContactModel("sideways", THESIS_PARAMS["straight"], FEATURES, np.zeros((0, 96)), [], 0.0)


def test_the_closed_form_for_binarised_histograms_is_scikit_learns_chi2_kernel():
    from sklearn.metrics.pairwise import chi2_kernel

    from workers.learners.contact.model import chi2_exp_kernel

    rng = np.random.default_rng(6)
    a, b = _histograms(rng, 40), _histograms(rng, 30)
    a[3, :36] = 0.0  # an empty local histogram (no outline point in the square)
    for part in (slice(0, 36), slice(36, 96)):
        assert np.allclose(chi2_exp_kernel(a[:, part], b[:, part], 2.0), chi2_kernel(a[:, part], b[:, part], gamma=2.0))
    general = rng.random((5, 10))  # not binarised: scikit-learn's kernel
    assert np.allclose(chi2_exp_kernel(general, general, 0.5), chi2_kernel(general, general, gamma=0.5))


def test_shared_cells_counted_on_bits_are_the_occupancies_product():
    """Up to 64 cells, the shared cells are a popcount of the rows' bits; past 64 a matrix product; both exact."""
    from workers.learners.contact.model import Histograms

    rng = np.random.default_rng(7)
    for cells in (1, 36, 60, 64, 65):
        rows = [(rng.random((n, cells)) < 0.3).astype(float) for n in (25, 18)]
        for part in rows:
            part[2] = 0.0  # an empty histogram
            part /= np.maximum(part.sum(axis=1, keepdims=True), 1.0)
        a, b = Histograms(rows[0]), Histograms(rows[1])
        assert (a.bits is not None) == (cells <= 64)
        expected = (rows[0] > 0).astype(int) @ (rows[1] > 0).astype(int).T
        assert np.array_equal(a.shared_cells(b), expected)
