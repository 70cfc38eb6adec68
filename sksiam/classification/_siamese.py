"""Dual Siamese networks that vote against the normal training windows."""

import copy
import io
import math
import warnings
import weakref
from numbers import Integral, Real

import numpy as np
import torch
from sklearn.utils._param_validation import Interval, StrOptions
from torch import nn

from ..networks import CNNEncoder, LSTMEncoder, SiameseNet
from ._fast import INFERENCE_OPTIONS, inference_backend, run_backend
from ._torch_base import (
    DEPRECATED_DICT,
    ENCODER_CONSTRAINTS,
    ENCODER_PARAMS,
    TRAIN_PRECISION_CONSTRAINT,
    TRAIN_PRECISION_DOC,
    _TorchWindowClassifier,
)
from ._torch_utils import eval_mode

__all__ = ["SiameseVotingClassifier"]

_ENCODERS = {"cnn": CNNEncoder, "lstm": LSTMEncoder}

# Fitted attributes holding torch objects; they are pickled through torch.save
# and always unpickled onto the CPU, so a model fitted on a GPU loads anywhere.
_TORCH_ATTRIBUTES = ("module_", "reference_embeddings_")

# Windows per encoder pass at prediction: large enough to batch the encoder
# well, small enough to bound its activations (an LSTM keeps every hidden state).
_ENCODE_BATCH = 512

# backend -> (the references_ it encoded, their embeddings); weak like _fast's
# cache of the backends, which builds a new backend when the weights change.
_BACKEND_REFERENCES = weakref.WeakKeyDictionary()


def _votes(logits, weights=None):
    """Erroneous votes: a pair votes 1 (or its reference's weight) when
    ``sigmoid(logit) > 0.5``."""
    different = torch.sigmoid(logits) > 0.5
    if weights is None:
        return different.sum(dim=-1)
    return (different * weights).sum(dim=-1)


def _by_class(y):
    """Indices of the normal (label 0) and the erroneous (label 1) windows."""
    y = torch.as_tensor(y)
    return torch.nonzero(y == 0).flatten(), torch.nonzero(y == 1).flatten()


def _sample_pairs(y, n_pairs, pair_balance, generator):
    """Draw one epoch of training pairs of window indices.

    Normal-normal pairs (target 0) join two *different* normal windows, which
    may come from the same row; erroneous-normal pairs (target 1) join an
    erroneous window (first) with a normal window (second). Indices are drawn
    uniformly with replacement, then the pairs are shuffled together.

    Parameters
    ----------
    y : tensor of shape (n_windows,)
        Window labels, 0 (normal) or 1 (erroneous).
    n_pairs : int
        Number of pairs.
    pair_balance : float
        Fraction of erroneous-normal pairs; their count is
        ``floor(pair_balance * n_pairs + 0.5)``.
    generator : torch.Generator
        Source of randomness (CPU).

    Returns
    -------
    first, second : int64 tensors of shape (n_pairs,)
        Window indices of the two sides of each pair.
    target : float32 tensor of shape (n_pairs,)
        0.0 for normal-normal, 1.0 for erroneous-normal.
    """
    normal, erroneous = _by_class(y)
    n_en = math.floor(pair_balance * n_pairs + 0.5)
    n_nn = n_pairs - n_en
    if n_nn and len(normal) < 2:
        raise ValueError(
            f"{n_nn} normal-normal pairs were asked for (n_pairs={n_pairs}, "
            f"pair_balance={pair_balance}), but the training data hold "
            f"{len(normal)} normal window(s); at least 2 are needed."
        )
    if n_en and (len(normal) == 0 or len(erroneous) == 0):
        raise ValueError(
            f"{n_en} erroneous-normal pairs were asked for, but the training data "
            f"hold {len(erroneous)} erroneous and {len(normal)} normal windows."
        )
    parts_first, parts_second = [], []
    if n_nn:
        i = torch.randint(len(normal), (n_nn,), generator=generator)
        # A non-zero shift modulo the count makes j uniform over the other windows.
        shift = torch.randint(1, len(normal), (n_nn,), generator=generator)
        parts_first.append(normal[i])
        parts_second.append(normal[(i + shift) % len(normal)])
    if n_en:
        parts_first.append(
            erroneous[torch.randint(len(erroneous), (n_en,), generator=generator)]
        )
        parts_second.append(
            normal[torch.randint(len(normal), (n_en,), generator=generator)]
        )
    first, second = torch.cat(parts_first), torch.cat(parts_second)
    target = torch.cat([torch.zeros(n_nn), torch.ones(n_en)])
    perm = torch.randperm(n_pairs, generator=generator)
    return first[perm], second[perm], target[perm]


def _sample_pooled_pairs(y, n_pairs, batch_size, pool, pair_balance, generator):
    """One epoch of training pairs, each batch's pairs among `pool` windows.

    For every batch of `batch_size` pairs (the last may be shorter), `pool`
    distinct windows are drawn without replacement: erroneous ones in the
    share they take of the pairs' windows, ``pair_balance / (2 -
    pair_balance)`` (at least one, and at least two normal windows, where
    both kinds of pair are asked for, as far as the data hold them); then the
    batch's pairs among them as :func:`_sample_pairs` draws them, which it
    returns as that function does.
    """
    y = torch.as_tensor(y)
    normal, erroneous = _by_class(y)
    n_err = round(pool * pair_balance / (2 - pair_balance))
    if pair_balance > 0:
        n_err = max(n_err, 1)
    # Room for the normal windows a pair needs: two, or one with no
    # normal-normal pairs.
    n_err = min(n_err, pool - (2 if pair_balance < 1 else 1), len(erroneous))
    n_normal = min(pool - n_err, len(normal))
    parts = []
    for start in range(0, n_pairs, batch_size):
        chosen = torch.cat(
            [
                normal[torch.randperm(len(normal), generator=generator)[:n_normal]],
                erroneous[torch.randperm(len(erroneous), generator=generator)[:n_err]],
            ]
        )
        first, second, target = _sample_pairs(
            y[chosen], min(batch_size, n_pairs - start), pair_balance, generator
        )
        parts.append((chosen[first], chosen[second], target))
    return tuple(torch.cat(part) for part in zip(*parts, strict=True))


def _encodes_per_window(encoder):
    """Whether `encoder` in training mode maps each window on its own, exactly.

    True when every module is one of torch's own (or :class:`LSTMEncoder`,
    whose forward is known) and none draws random numbers or batch statistics
    in training mode: no batch norm, no dropout, no RReLU. Such an encoder
    gives a window the same embedding wherever it sits in a batch, so encoding
    each distinct window of a batch once and reusing its embedding for every
    pair it is in is the same computation as encoding it per pair; the
    gradient sums over the uses either way. Any other module (a user's own
    forward may call functional dropout) keeps the per-pair encoding.
    """
    for module in encoder.modules():
        known = type(module) is LSTMEncoder or type(module).__module__.startswith(
            "torch.nn.modules."
        )
        if isinstance(module, nn.modules.dropout._DropoutNd):
            p = module.p
        else:
            p = getattr(module, "dropout", 0)
        if (
            not known
            or isinstance(module, (nn.modules.batchnorm._BatchNorm, nn.RReLU))
            or not isinstance(p, Real)
            or p > 0
        ):
            return False
    return True


def _pair_logits(net, X, first, second, *, unique):
    """Training logits of the pairs ``(X[first[k]], X[second[k]])``.

    One encoder pass per batch. With `unique`, it encodes each distinct window
    once and gathers its embedding for every pair it is in (for encoders where
    :func:`_encodes_per_window` holds: the same loss and gradients, up to
    float rounding, for fewer windows encoded). Otherwise both sides of every
    pair go through the encoder together, so batch-norm statistics and dropout
    masks are per use, as they always were.
    """
    index = torch.cat([first, second])
    if unique:
        index, inverse = torch.unique(index, return_inverse=True)
        embeddings = net.encode(X[index])[inverse]
    else:
        embeddings = net.encode(X[index])
    return net.compare(embeddings[: len(first)], embeddings[len(first) :])


@torch.no_grad()
def _encode(net, windows, batch_size):
    """Encode windows in batches of `batch_size`."""
    return _cat(
        [
            net.encode(windows[start : start + batch_size])
            for start in range(0, len(windows), batch_size)
        ]
    )


def _cat(parts):
    """``torch.cat(parts)``, without the copy of a single part (one window)."""
    return parts[0] if len(parts) == 1 else torch.cat(parts)


@torch.no_grad()
def _cached_votes(net, windows, reference_embeddings, batch_size, weights=None):
    """Erroneous votes of each window against pre-encoded references.

    Each window is encoded once (in batches of ``_ENCODE_BATCH``); then chunks
    of ``max(1, batch_size // n_refs)`` windows are compared with every
    reference in one head pass over the ``(chunk, n_refs, d)`` tensor of
    ``|e_i - r_j|``.

    Parameters
    ----------
    net : SiameseNet
        In eval mode, on the device of `windows`.
    windows : tensor of shape (n_windows, n_channels, window)
        Input windows.
    reference_embeddings : tensor of shape (n_refs, d)
        ``net.encode(references)``.
    batch_size : int
        Pairs per head pass (at least one window per pass).
    weights : int64 tensor of shape (n_refs,), default=None
        What each reference's vote counts for (one when None).

    Returns
    -------
    votes : int64 tensor of shape (n_windows,)
        Number (total weight) of references each window was judged different
        from.
    """
    embeddings = _encode(net, windows, _ENCODE_BATCH)
    refs = reference_embeddings[None, :, :]
    return _chunked_votes(embeddings, refs, batch_size, net.compare, weights)


def _chunked_votes(embeddings, references, batch_size, compare, weights=None):
    """Votes of encoded windows against encoded references, in chunks.

    ``compare(chunk, references)`` gives the logits of the chunk's windows
    (shape ``(chunk, 1, d)``) against every reference, ``(chunk, n_refs)``;
    a chunk holds ``max(1, batch_size // n_refs)`` windows.
    """
    step = max(1, batch_size // references.shape[-2])
    return _cat(
        [
            _votes(
                compare(embeddings[start : start + step, None, :], references), weights
            )
            for start in range(0, len(embeddings), step)
        ]
    )


def _select_prototypes(embeddings, method, n_prototypes, random_state):
    """Prototypes among reference embeddings, and how many references each is.

    Every prototype is one of the rows of `embeddings` (an actual reference
    window's embedding, never a centre), so the head compares inputs with
    embeddings like those it was trained on. Each row then counts for its
    nearest prototype (Euclidean distance in embedding space): the weights.

    Parameters
    ----------
    embeddings : ndarray of shape (n_refs, d)
        Embeddings of the candidate references (normal training windows).
    method : {"all", "kmeans", "kmedoids", "farthest"}
        ``"kmeans"``: :class:`~sklearn.cluster.KMeans` (one k-means++ start),
        then the member of each cluster nearest its centre; ``"kmedoids"``:
        those, refined by alternating k-medoids (each cluster's member of
        least total distance to the others, then reassignment, until stable);
        ``"farthest"``: greedy farthest-point traversal from the row nearest
        the mean (deterministic). ``"all"`` keeps every row.
    n_prototypes : int
        Number of prototypes; at least ``n_refs`` keeps every row.
    random_state : int
        Seeds KMeans.

    Returns
    -------
    index : int64 ndarray of shape (k,)
        Sorted positions of the prototypes among the rows, ``k <= n_prototypes``
        (fewer only where rows coincide).
    weights : int64 ndarray of shape (k,)
        Rows nearest each prototype (positive, summing to ``n_refs``).
    """
    from sklearn.metrics import euclidean_distances, pairwise_distances_argmin

    n = len(embeddings)
    if method == "all" or n_prototypes >= n:
        return np.arange(n), np.ones(n, dtype=np.int64)
    E = np.asarray(embeddings, dtype=np.float64)
    if method == "farthest":
        start = pairwise_distances_argmin(E.mean(axis=0, keepdims=True), E)[0]
        index = [start]
        gap = euclidean_distances(E, E[[start]]).ravel()
        while len(index) < n_prototypes and gap.max() > 0:
            index.append(int(gap.argmax()))
            gap = np.minimum(gap, euclidean_distances(E, E[index[-1:]]).ravel())
        index = np.asarray(index)
    else:
        from sklearn.cluster import KMeans

        km = KMeans(n_prototypes, n_init=1, random_state=random_state).fit(E)
        members = [np.flatnonzero(km.labels_ == c) for c in range(n_prototypes)]
        index = np.array(
            [
                m[euclidean_distances(E[m], km.cluster_centers_[[c]]).argmin()]
                for c, m in enumerate(members)
                if len(m)
            ]
        )
        for _ in range(100 if method == "kmedoids" else 0):
            labels = pairwise_distances_argmin(E, E[index])
            new = index.copy()
            for c in range(len(index)):
                m = np.flatnonzero(labels == c)
                if len(m):
                    new[c] = m[euclidean_distances(E[m]).sum(axis=1).argmin()]
            if np.array_equal(new, index):
                break
            index = new
    weights = np.bincount(pairwise_distances_argmin(E, E[index]), minlength=len(index))
    order = np.argsort(index)
    keep = order[weights[order] > 0]
    return index[keep].astype(np.int64), weights[keep].astype(np.int64)


@torch.no_grad()
def _naive_votes(net, windows, references):
    """Erroneous votes computed the original way, re-encoding every pair.

    For each window ``x_i``: ``net(x_i repeated n_refs times, references)``.
    Kept as the reference implementation for tests and benchmarks.

    Parameters
    ----------
    net : SiameseNet
        In eval mode, on the device of `windows`.
    windows : tensor of shape (n_windows, n_channels, window)
        Input windows.
    references : tensor of shape (n_refs, n_channels, window)
        Reference windows.

    Returns
    -------
    votes : int64 tensor of shape (n_windows,)
    """
    n_refs = len(references)
    return torch.stack(
        [_votes(net(x.expand(n_refs, -1, -1), references)) for x in windows]
    )


class SiameseVotingClassifier(_TorchWindowClassifier):
    """Dual Siamese network that votes each window against normal references.

    Binary error detector of Li, Hutchinson & Alemzadeh (ICRA 2022). A shared
    encoder (the paper's CNN or LSTM encoder, or your own) maps both windows of
    a pair to embeddings ``e1, e2``; a fully connected head maps ``|e1 - e2|``
    to the logit that the two windows belong to different classes.

    Training draws, afresh at every epoch, `n_pairs` pairs of training windows:
    normal-normal pairs (target 0) and erroneous-normal pairs (target 1), in
    the proportion `pair_balance`. A normal-normal pair never joins a window
    with itself, but may join two windows of the same row (gesture instance).
    Loss is binary cross-entropy on the logits, optimised with Adam.

    Prediction pairs every input window with each normal training window (the
    *references*, all of them unless `max_references` caps them); each pair
    votes "erroneous" when ``sigmoid(logit) > 0.5``. The window probabilities
    are ``[1 - f, f]`` with ``f`` the fraction of erroneous votes, and rows
    aggregate their windows as `aggregate` says. A tie (``f == 0.5``) predicts
    the normal class. The references are encoded
    once at the end of ``fit`` (``reference_embeddings_``) and every input
    window once per call, so a prediction costs one encoder pass per input
    window and one head pass per (window, reference) pair, batched.

    The problem must be binary: the **erroneous** class is `pos_label` and the
    **normal** class the other one.

    Parameters
    ----------
    encoder : {"cnn", "lstm"}, nn.Module or callable, default="cnn"
        ``"cnn"``: :class:`~sksiam.networks.CNNEncoder`; ``"lstm"``:
        :class:`~sksiam.networks.LSTMEncoder`, both sized from the training
        windows and the size parameters below. A callable is called as
        ``encoder(n_channels, window)`` (bind its own sizes with
        :func:`functools.partial`) and must return a module with an integer
        ``output_dim``. A module instance (with ``output_dim``) is copied at
        each ``fit`` and trained from its current weights (`random_state` then
        does not control its initialisation).
    conv_channels : tuple of int, default=(64, 128)
        Output channels of each convolution block (``encoder="cnn"``).
    kernel_size : int, default=5
        Convolution kernel size, no padding (``encoder="cnn"``). With the
        default sizes the windows need at least 16 samples; shorter ones are
        refused in ``fit`` with an error giving the minimum length.
    pool : int, default=2
        Max-pooling size (``encoder="cnn"``).
    dropout : float, default=0.2
        Dropout in the convolution blocks (``encoder="cnn"``).
    hidden_sizes : tuple of int, default=(512, 128, 64)
        Hidden size of each LSTM layer (``encoder="lstm"``).

        The defaults are the paper's sizes; the sizes of the other encoder
        (and all of them for a callable or a module) are ignored.
    encoder_params : dict, default=None
        Deprecated: the dict these sizes were given in (or the keyword
        arguments of a callable encoder); it still overrides them, with a
        ``FutureWarning``.
    head_hidden : tuple of int, default=(256, 32, 16)
        Hidden layer sizes of the head.
    head_dropout : float, default=0.0
        Dropout in the head.
    n_pairs : int or float, default=2000
        Training pairs drawn per epoch. A float is a multiple of the number of
        training windows (rounded up).
    pair_balance : float, default=0.5
        Fraction of erroneous-normal pairs among the `n_pairs`.
    pair_pool : int, default=None
        Windows each training batch draws its pairs among. ``None``: the two
        windows of every pair come from all the training windows. An int:
        every batch first draws this many distinct training windows (the
        erroneous ones in the share they take of the pairs' windows), then
        its `batch_size` pairs among them, so the pairs of a batch share
        windows and an encoder that maps each window on its own (the LSTM
        encoder; see Notes) encodes at most `pair_pool` windows per batch
        instead of up to ``2 * batch_size``. A faster fit, but a different
        one: see the performance page of the documentation for its measured
        cost and accuracy.
    max_references : int, default=None
        Cap on the number of normal training windows used as references; when
        there are more, this many are drawn without replacement (seeded by
        `random_state`). ``None`` uses them all.
    references : {"all", "kmeans", "kmedoids", "farthest"}, default="all"
        Which of those normal training windows each input is compared with.
        ``"all"``: every one, so the cost of a window grows with the training
        data. The others keep `n_prototypes` *prototypes*, chosen at the end
        of ``fit`` from the embeddings of the training normal windows only
        (never from prediction data), so the cost stays bounded:
        ``"kmeans"``, the window nearest the centre of each k-means cluster
        (:class:`~sklearn.cluster.KMeans`, seeded by `random_state`);
        ``"kmedoids"``, those refined into k-medoids; ``"farthest"``, greedy
        farthest-point sampling (deterministic). Prototypes are actual
        windows, not centres: the head only ever saw differences of real
        windows' embeddings. Each prototype's vote counts for the normal
        windows nearest it in embedding space (``reference_weights_``), so
        the vote fraction approximates the vote of all of them.
    n_prototypes : int, default=64
        Number of prototypes when `references` is not ``"all"``; with at
        least as many as there are normal windows, all of them are kept and
        the vote is exactly that of ``references="all"``.
    lr : float, default=1e-3
        Adam learning rate.
    batch_size : int, default=64
        Training pairs per optimisation step.
    max_epochs : int, default=10
        Training epochs.
    predict_batch_size : int, default=16384
        Pairs compared in one head pass when voting: the encoded inputs are
        compared with all references in chunks of
        ``max(1, predict_batch_size // n_references)`` windows. Memory grows
        with it (about ``predict_batch_size * d`` floats, ``d`` the embedding
        size); the votes do not depend on it.
    device : str or torch.device, default="cpu"
        Where to train and predict. A model whose device is CUDA predicts on
        the CPU, with a warning, where CUDA is not available (e.g. after
        loading it on a CPU-only machine).
    inference : {"float32", "int8", "onnx", "onnx-int8"}, default="float32"
        How prediction runs the fitted network; read when predicting, so it
        can be changed on a fitted model with ``set_params`` (``fit`` chooses
        the prototypes in float32, whatever `train_precision`). ``"float32"``
        runs the torch module on `device`. The others run the encoder and the head
        on the CPU, each from a copy built from the float32 weights when
        first needed (and rebuilt if they change), and encode the references
        with that same encoder, once: ``"int8"``, torch's dynamic
        quantization of the LSTM and linear layers (int8 weights,
        activations quantized per call); ``"onnx"``, the encoder and the head
        exported to ONNX and run by ONNX Runtime in float32 (the same
        embeddings and logits to float32 rounding, so the same votes but for
        pairs at the threshold); ``"onnx-int8"``, the same with the weights
        of the LSTM and linear layers in int8 (convolutions stay float32).
        The ONNX options need the ``onnx`` extra (``pip install
        'sksiam[onnx]'``). With int8 weights a pair near the threshold may
        change its vote, which moves its window's vote fraction by its
        reference's weight share: in the tests, by at most 0.01 on average
        and 0.05 with every reference a vote, 97 % of the labels kept; on the
        real data 99-100 % kept, but the window ROC AUC of a Siamese-LSTM
        moved by up to 0.02 (the performance page of the documentation has
        these figures and the speed of each option). Saved models keep the
        option and their float32 weights.
    {train_precision}
    random_state : int, RandomState instance or None, default=None
        Seeds the initial weights, dropout, the pair sampling, the
        reference subsampling and k-means. With an int, fits on the CPU are
        repeatable to the bit.
    verbose : int, default=0
        Print the mean training loss of every epoch when positive.
    aggregate : {"mean", "majority", "any"}, default="mean"
        How window probabilities become a row probability; see
        :func:`~sksiam.classification.aggregate_rows`.
    pos_label : int, bool or str, default=1
        The erroneous class; the other class is the normal one, whose
        training windows are the references. Labels without it (``"error"`` /
        ``"normal"`` with the default) are refused with an error naming
        ``pos_label``.
    warm_start : bool, default=False
        An audit tool, not for model selection: when True, a second ``fit``
        continues training the fitted network from its current weights, with
        a new Adam optimizer, instead of building a new one; the architecture
        parameters must be unchanged (a change raises) and the windows of the
        same shape, and the references are those of the new training windows.
        It reproduces protocols where one model keeps training from fold to
        fold (see ``sksiam reproduce --audit carry-over``), which leaks each
        fold's test data into later folds' models. Keep it False for cross-validation.

    Attributes
    ----------
    classes_ : ndarray of shape (2,)
        Class labels, sorted; `pos_label` is the erroneous one.
    module_ : sksiam.networks.SiameseNet
        The trained network (in eval mode).
    references_ : ndarray of shape (n_references, n_channels, window)
        The normal training windows used as references.
    reference_indices_ : ndarray of shape (n_references,)
        Their positions among the training windows (row after row).
    reference_embeddings_ : torch.Tensor of shape (n_references, d)
        ``module_.encode(references_)``, computed once at the end of ``fit``.
    reference_weights_ : ndarray of shape (n_references,)
        How many normal training windows each reference's vote counts for
        (int64): all ones with ``references="all"``, the prototypes' cluster
        sizes otherwise; their sum is the number of candidate windows. The
        window probability is the weighted fraction of erroneous votes.
    loss_curve_ : list of float
        Mean training loss of each epoch.
    n_pairs_ : int
        Training pairs drawn per epoch.
    n_channels_ : int
        Channels of the windows seen in ``fit``.
    window_length_ : int
        Length of the windows seen in ``fit``.
    n_features_in_ : int
        Number of features, only when ``fit`` got a 2-D array.

    See Also
    --------
    sksiam.networks.SiameseNet : The torch module trained here.
    sksiam.classification.WindowClassifier : Single-input window detector.

    Notes
    -----
    The original implementation enumerated every pair of instances times every
    pair of their windows, and re-encoded both windows of each pair at
    prediction; here pairs are sampled, and prediction reuses the cached
    reference embeddings, which gives the same votes.

    In training with `pair_pool`, an encoder built only of torch's own
    modules (or the LSTM encoder) with no batch norm and no dropout encodes
    each distinct window of a batch once, and its embedding serves every pair
    it is in: the loss and gradients are those of encoding it per pair, up to
    float rounding. Without `pair_pool` (the default), and for the CNN encoder
    (batch norm, dropout) and encoders of your own, both windows of every pair
    are encoded, so default fits are those of earlier releases bit for bit
    (float rounding alone changes an LSTM's trained weights and the documented
    figures).

    Examples
    --------
    >>> import numpy as np
    >>> from sksiam.classification import SiameseVotingClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(20) % 2
    >>> X = [rng.normal(size=(3, 2, 12)) + 2 * label for label in y]
    >>> clf = SiameseVotingClassifier(
    ...     conv_channels=(8,), kernel_size=3, head_hidden=(16,), n_pairs=200,
    ...     lr=0.01, max_epochs=5, random_state=0,
    ... ).fit(X, y)
    >>> clf.predict(X[:4])
    array([0, 1, 0, 1])
    >>> clf.references_.shape  # 10 normal rows of 3 windows
    (30, 2, 12)

    String labels name the erroneous class with `pos_label`; the references
    are then the ``"normal"`` windows:

    >>> labels = np.where(y == 1, "error", "normal")
    >>> clf = clf.set_params(pos_label="error").fit(X, labels)
    >>> clf.predict(X[:4]).tolist()
    ['normal', 'error', 'normal', 'error']
    >>> clf.references_.shape
    (30, 2, 12)

    A bounded reference set: 4 k-means prototypes among those 30 windows, each
    vote weighted by the number of windows nearest it:

    >>> clf = clf.set_params(references="kmeans", n_prototypes=4).fit(X, labels)
    >>> clf.references_.shape, clf.reference_weights_.tolist()
    ((4, 2, 12), [7, 11, 10, 2])
    >>> clf.predict(X[:4]).tolist()
    ['normal', 'error', 'normal', 'error']

    The fitted network, run with int8 weights (torch's dynamic quantization):

    >>> clf.set_params(inference="int8").predict(X[:4]).tolist()
    ['normal', 'error', 'normal', 'error']
    """

    _parameter_constraints: dict = {
        **_TorchWindowClassifier._parameter_constraints,
        **ENCODER_CONSTRAINTS,
        "encoder": [StrOptions(set(_ENCODERS)), callable],
        "encoder_params": DEPRECATED_DICT,
        "n_pairs": [
            Interval(Integral, 1, None, closed="left"),
            Interval(Real, 0, None, closed="neither"),
        ],
        "pair_balance": [Interval(Real, 0, 1, closed="both")],
        "pair_pool": [Interval(Integral, 3, None, closed="left"), None],
        **TRAIN_PRECISION_CONSTRAINT,
        "max_references": [Interval(Integral, 1, None, closed="left"), None],
        "references": [StrOptions({"all", "kmeans", "kmedoids", "farthest"})],
        "n_prototypes": [Interval(Integral, 1, None, closed="left")],
        "predict_batch_size": [Interval(Integral, 1, None, closed="left")],
        "inference": [StrOptions(set(INFERENCE_OPTIONS))],
    }

    _binary_only = True
    _deprecated_architecture = "encoder_params"

    def __init__(
        self,
        encoder="cnn",
        *,
        conv_channels=(64, 128),
        kernel_size=5,
        pool=2,
        dropout=0.2,
        hidden_sizes=(512, 128, 64),
        encoder_params=None,
        head_hidden=(256, 32, 16),
        head_dropout=0.0,
        n_pairs=2000,
        pair_balance=0.5,
        pair_pool=None,
        max_references=None,
        references="all",
        n_prototypes=64,
        lr=1e-3,
        batch_size=64,
        max_epochs=10,
        predict_batch_size=16384,
        device="cpu",
        inference="float32",
        train_precision="float32",
        random_state=None,
        verbose=0,
        aggregate="mean",
        pos_label=1,
        warm_start=False,
    ):
        self.encoder = encoder
        self.conv_channels = conv_channels
        self.kernel_size = kernel_size
        self.pool = pool
        self.dropout = dropout
        self.hidden_sizes = hidden_sizes
        self.encoder_params = encoder_params
        self.head_hidden = head_hidden
        self.head_dropout = head_dropout
        self.n_pairs = n_pairs
        self.pair_balance = pair_balance
        self.pair_pool = pair_pool
        self.max_references = max_references
        self.references = references
        self.n_prototypes = n_prototypes
        self.lr = lr
        self.batch_size = batch_size
        self.max_epochs = max_epochs
        self.predict_batch_size = predict_batch_size
        self.device = device
        self.inference = inference
        self.train_precision = train_precision
        self.random_state = random_state
        self.verbose = verbose
        self.aggregate = aggregate
        self.pos_label = pos_label
        self.warm_start = warm_start

    def _architecture_values(self, head_hidden):
        """The architecture parameters a warm fit must find unchanged."""
        values = {"head_hidden": head_hidden, "head_dropout": self.head_dropout}
        if isinstance(self.encoder, str):
            values["encoder"] = self.encoder
            values.update(
                self._architecture(
                    ENCODER_PARAMS[self.encoder], deprecated="encoder_params"
                )
            )
        return values

    def _build_encoder(self, n_channels, window):
        if isinstance(self.encoder, nn.Module):
            if isinstance(self.encoder_params, dict) and self.encoder_params:
                raise ValueError(
                    "encoder_params only applies when encoder is 'cnn', 'lstm' or a "
                    f"callable; got a module instance and encoder_params="
                    f"{self.encoder_params}."
                )
            enc = copy.deepcopy(self.encoder)
        else:
            if isinstance(self.encoder, str):
                factory = _ENCODERS[self.encoder]
                params = self._architecture(
                    ENCODER_PARAMS[self.encoder], deprecated="encoder_params"
                )
            else:
                factory, params = self.encoder, self._deprecated_dict("encoder_params")
            try:
                enc = factory(n_channels, window, **params)
            except TypeError as exc:
                raise TypeError(
                    f"Could not build the encoder {self.encoder!r} for windows of "
                    f"{n_channels} channels x {window} samples with {params}: {exc}"
                ) from exc
            if not isinstance(enc, nn.Module):
                raise TypeError(
                    f"The encoder callable {self.encoder!r} returned "
                    f"{type(enc).__name__}; expected a torch.nn.Module."
                )
        dim = getattr(enc, "output_dim", None)
        if not isinstance(dim, Integral) or isinstance(dim, bool) or dim < 1:
            raise ValueError(
                f"The encoder {type(enc).__name__} needs a positive integer "
                f"`output_dim` attribute (its embedding size); got {dim!r}."
            )
        # One window through the encoder: a wrong output size fails here with
        # the shapes, not deep inside the head.
        was_training = enc.training
        enc.eval()
        try:
            with torch.no_grad():
                param = next(enc.parameters(), None)
                probe = torch.zeros(
                    1,
                    n_channels,
                    window,
                    device=None if param is None else param.device,
                )
                out_shape = tuple(enc(probe).shape)
        except RuntimeError as exc:
            raise ValueError(
                f"The encoder {type(enc).__name__} failed on a window of "
                f"{n_channels} channels x {window} samples: {exc}"
            ) from exc
        finally:
            enc.train(was_training)
        if out_shape != (1, dim):
            raise ValueError(
                f"The encoder {type(enc).__name__} maps a window of {n_channels} "
                f"channels x {window} samples to shape {out_shape}; its output_dim "
                f"says (1, {dim})."
            )
        return enc

    def _predict_device(self):
        """`device`, or the CPU (warning) where CUDA is missing: a loaded model."""
        device = torch.device(self.device)
        if device.type == "cuda" and not torch.cuda.is_available():
            warnings.warn(
                f"{type(self).__name__} has device={self.device!r} but CUDA is not "
                "available on this machine; predicting on the CPU.",
                UserWarning,
                stacklevel=5,
            )
            device = torch.device("cpu")
        return device

    def _is_trained(self):
        return hasattr(self, "module_")

    def _train(self, windows, y, side, *, device, seed, rng, warm):
        pos = self._positive_index("voting against the normal windows")
        # Window labels as the pair sampler reads them: 1 erroneous, 0 normal.
        erroneous = (y == pos).astype(np.int64)
        head_hidden = self._head_hidden()
        n_windows = len(windows)
        if isinstance(self.n_pairs, Integral):
            n_pairs = int(self.n_pairs)
        else:
            n_pairs = max(1, math.ceil(self.n_pairs * n_windows))

        if warm and self.references_.shape[1:] != windows.shape[1:]:
            raise ValueError(
                f"{type(self).__name__}(warm_start=True) continues training the "
                "fitted network, which was built for windows of "
                f"{self.references_.shape[1]} channels x "
                f"{self.references_.shape[2]} samples; this fit has "
                f"{windows.shape[1]} x {windows.shape[2]}. Use warm_start=False "
                "for a new network."
            )
        architecture = self._architecture_values(head_hidden)
        built = getattr(self, "_built_architecture", None) if warm else None
        if built is not None and built != architecture:
            raise ValueError(
                f"{type(self).__name__}(warm_start=True) continues training the "
                "fitted network, but its architecture parameters changed since it "
                "was built: "
                + ", ".join(
                    f"{k} {built.get(k)!r} -> {architecture.get(k)!r}"
                    for k in sorted(set(built) | set(architecture))
                    if built.get(k) != architecture.get(k)
                )
                + ". Use warm_start=False for a new network."
            )
        X = torch.tensor(windows, device=device)
        y_t = torch.as_tensor(erroneous)
        generator = torch.Generator().manual_seed(seed)
        losses = []
        if warm:
            net = self.module_.to(device)
        else:
            net = SiameseNet(
                self._build_encoder(*windows.shape[1:]), head_hidden, self.head_dropout
            ).to(device)
        optimizer = torch.optim.Adam(net.parameters(), lr=self.lr)
        loss_fn = nn.BCEWithLogitsLoss()
        # Encoding each distinct window of a batch once is the same loss up to
        # float rounding, which is enough to change an LSTM's trained weights
        # and so the documented default figures: only the pooled fit, whose
        # batches share windows by design, takes it.
        unique = self.pair_pool is not None and _encodes_per_window(net.encoder)
        # The float32 default runs no autocast: its fits are those of before.
        with self._training_precision(device):
            for epoch in range(self.max_epochs):
                net.train()
                if self.pair_pool is None:
                    first, second, target = _sample_pairs(
                        y_t, n_pairs, self.pair_balance, generator
                    )
                else:
                    first, second, target = _sample_pooled_pairs(
                        y_t,
                        n_pairs,
                        self.batch_size,
                        self.pair_pool,
                        self.pair_balance,
                        generator,
                    )
                first, second = first.to(device), second.to(device)
                target = target.to(device)
                total = 0.0
                for start in range(0, n_pairs, self.batch_size):
                    stop = start + self.batch_size
                    logits = _pair_logits(
                        net, X, first[start:stop], second[start:stop], unique=unique
                    )
                    loss = loss_fn(logits, target[start:stop])
                    optimizer.zero_grad()
                    loss.backward()
                    optimizer.step()
                    total += loss.item() * len(logits)
                losses.append(total / n_pairs)
                if self.verbose:
                    print(
                        f"epoch {epoch + 1}/{self.max_epochs}  "
                        f"train loss {losses[-1]:.4f}"
                    )
        net.eval()

        ref_idx = np.flatnonzero(erroneous == 0)
        if self.max_references is not None and self.max_references < len(ref_idx):
            ref_idx = np.sort(rng.choice(ref_idx, self.max_references, replace=False))
        self.module_ = net
        self._built_architecture = architecture
        self._set_references(
            windows,
            ref_idx,
            _encode(net, X[torch.as_tensor(ref_idx, device=device)], _ENCODE_BATCH),
            rng,
        )
        self.loss_curve_ = losses
        self.n_pairs_ = n_pairs
        self._erroneous = pos

    def _set_references(self, windows, candidates, embeddings, rng):
        """Keep the references among the normal training windows `candidates`.

        `candidates` are positions in `windows`, `embeddings` their encodings;
        `references` and `n_prototypes` say which to keep, `rng` seeds k-means
        (drawn from only when `references` is not ``"all"``, so the default
        fit draws as it always did).
        """
        seed = None if self.references == "all" else rng.randint(2**31 - 1)
        keep, weights = _select_prototypes(
            embeddings.cpu().numpy(), self.references, self.n_prototypes, seed
        )
        self.reference_indices_ = candidates[keep]
        self.references_ = windows[self.reference_indices_].copy()
        self.reference_embeddings_ = embeddings[
            torch.as_tensor(keep, device=embeddings.device)
        ]
        self.reference_weights_ = weights

    def _vote_counts(self, windows):
        """Erroneous votes of every window (an int64 ndarray)."""
        inference = getattr(self, "inference", "float32")  # models saved before it
        if inference != "float32":
            return self._backend_vote_counts(windows, inference)
        device = self._predict_device()
        # The module and the embeddings always share a device; moving only on
        # a change saves a walk over every parameter at each call.
        if self.reference_embeddings_.device != device:
            self.module_.to(device)
            self.reference_embeddings_ = self.reference_embeddings_.to(device)
        # No copy on the CPU (the windows are only read); eval_mode switches
        # only the submodules in training mode, cheaper than Module.eval() on
        # one window.
        X = torch.as_tensor(windows, device=device)
        weights = self._vote_weights()
        if weights is not None:
            weights = torch.as_tensor(weights, device=device)
        # inference_mode: less bookkeeping per op than no_grad alone.
        with eval_mode(self.module_), torch.inference_mode():
            votes = _cached_votes(
                self.module_,
                X,
                self.reference_embeddings_,
                self.predict_batch_size,
                weights,
            )
        return votes.cpu().numpy()

    def _backend_vote_counts(self, windows, inference):
        """:meth:`_vote_counts` with the encoder and the head run by backends.

        The backends run on the CPU, from copies of the float32 network built
        on first use (see :func:`~sksiam.classification._fast.inference_backend`);
        the references are encoded by the same backend as the inputs, once.
        """
        encode = inference_backend(
            self.module_.encoder, inference, shape=self.references_.shape[1:]
        )
        cached = _BACKEND_REFERENCES.get(encode)
        if cached is None or cached[0] is not self.references_:
            references = run_backend(encode, self.references_).numpy()
            cached = (self.references_, references.astype(np.float32))
            _BACKEND_REFERENCES[encode] = cached
        references = cached[1]
        n_refs, dim = references.shape
        head = inference_backend(self.module_.head, inference, shape=(dim,))
        embeddings = run_backend(encode, windows).numpy().astype(np.float32)
        weights = self._vote_weights()
        if weights is not None:
            weights = torch.as_tensor(weights)

        def compare(chunk, refs):
            pairs = SiameseNet.pair_features(chunk, refs).reshape(-1, dim)
            return run_backend(head, pairs).reshape(len(chunk), n_refs)

        return _chunked_votes(
            embeddings, references, self.predict_batch_size, compare, weights
        ).numpy()

    def _vote_weights(self):
        """``reference_weights_``, or None where every vote counts once."""
        # A model saved before prototypes has no weights: all ones.
        weights = getattr(self, "reference_weights_", None)
        if weights is None or len(weights) == weights.sum():
            return None
        return weights

    def _predict_proba_windows(self, windows):
        weights = self._vote_weights()
        total = len(self.reference_embeddings_) if weights is None else weights.sum()
        f = self._vote_counts(windows) / total
        # A model saved before pos_label had its erroneous class at 1.
        pos = getattr(self, "_erroneous", 1)
        proba = np.empty((len(f), 2))
        proba[:, pos], proba[:, 1 - pos] = f, 1.0 - f
        return proba

    def _labels(self, proba):
        # Erroneous only on a majority of votes: a tie is normal, whichever
        # column the normal class sorts to.
        pos = getattr(self, "_erroneous", 1)
        return self.classes_[np.where(proba[:, pos] > 0.5, pos, 1 - pos)]

    def __getstate__(self):
        # object.__getstate__ may hand back the live __dict__: copy before editing.
        state = dict(super().__getstate__())
        for key in _TORCH_ATTRIBUTES:
            if key in state:
                buffer = io.BytesIO()
                torch.save(state[key], buffer)
                state[key] = buffer.getvalue()
        return state

    def __setstate__(self, state):
        state = dict(state)
        for key in _TORCH_ATTRIBUTES:
            if isinstance(state.get(key), bytes):
                # Always onto the CPU: prediction moves them to `device` if it can.
                state[key] = torch.load(
                    io.BytesIO(state[key]), map_location="cpu", weights_only=False
                )
        super().__setstate__(state)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags


SiameseVotingClassifier.__doc__ = SiameseVotingClassifier.__doc__.replace(
    "    {train_precision}\n", TRAIN_PRECISION_DOC
)
