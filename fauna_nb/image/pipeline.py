"""Pipelines: ordered, JSON-serialisable lists of image operations.

A :class:`Pipeline` is immutable. It prepares its operations once per input
frame size (allocating every intermediate buffer then) and reuses them for each
frame, so the per-frame cost is that of the OpenCV calls themselves.
"""

from __future__ import annotations

import inspect
import json
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from fauna_nb.image._kernel import Kernel, check_image, run_kernel
from fauna_nb.image.operations import OPERATIONS, canonical_name

__all__ = ["Pipeline", "Step", "edge_pipeline", "hue_pipeline"]

_FORMAT = "fauna_nb.image.Pipeline"
_VERSION = 1
_MAX_PLANS = 8  # frame sizes kept prepared per pipeline


def _plain(value):
    """Convert parameter values to plain JSON types (lists, not tuples or arrays)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class Step:
    """One operation of a pipeline and its parameters.

    Attributes
    ----------
    op : str
        Operation name, a key of :data:`~fauna_nb.image.operations.OPERATIONS`.
    params : Mapping
        Keyword parameters (JSON types), read-only; parameters left out are
        stored with their default values.
    """

    op: str
    params: Mapping

    @classmethod
    def create(cls, op, params=None) -> Step:
        """Validate ``op`` and ``params`` and build a step."""
        name = canonical_name(op)
        if params is None:
            params = {}
        if not isinstance(params, Mapping):
            raise TypeError(
                f"parameters of step {name!r} must be a dict, got {type(params).__name__}"
            )
        plain = _plain(dict(params))
        try:
            plain = json.loads(json.dumps(plain, allow_nan=False))
        except (TypeError, ValueError) as err:
            raise TypeError(
                f"parameters of step {name!r} must be JSON-serialisable: {err}"
            ) from None
        operation = OPERATIONS[name]
        try:
            bound = inspect.signature(operation.make).bind(None, None, **plain)
        except TypeError:
            raise TypeError(
                f"step {name!r} got parameters {sorted(plain)}; it accepts "
                f"{list(operation.parameters())}"
            ) from None
        bound.apply_defaults()  # store every parameter, so equal settings compare equal
        full = dict(list(bound.arguments.items())[2:])
        return cls(name, MappingProxyType(json.loads(json.dumps(_plain(full)))))

    def to_dict(self) -> dict:
        """``{"op": name, "params": {...}}``."""
        return {"op": self.op, "params": dict(self.params)}

    def __repr__(self) -> str:
        return f"({self.op!r}, {dict(self.params)!r})"


def _as_step(item) -> Step:
    if isinstance(item, Step):
        return item
    if isinstance(item, str):
        return Step.create(item)
    if isinstance(item, Mapping):
        if "op" not in item:
            raise ValueError(f"a step given as a dict needs an 'op' key, got keys {sorted(item)}")
        extra = set(item) - {"op", "params"}
        if extra:
            raise ValueError(f"unexpected keys {sorted(extra)} in step {item!r}")
        return Step.create(item["op"], item.get("params"))
    if isinstance(item, (tuple, list)) and len(item) in (1, 2):
        return Step.create(*item)
    raise TypeError(
        "a pipeline step must be a name, a (name, params) pair, a {'op', 'params'} dict or a "
        f"Step; got {item!r}"
    )


class _Plan:
    """Kernels and intermediate buffers for one input shape and dtype."""

    def __init__(self, kernels: list[Kernel]):
        self.kernels = kernels
        self.buffers = [np.empty(k.out_shape, k.out_dtype) for k in kernels[:-1]]
        self.lock = threading.Lock()

    def run(self, image: np.ndarray, out: np.ndarray) -> None:
        with self.lock:
            src = image
            for kernel, buf in zip(self.kernels[:-1], self.buffers, strict=True):
                kernel.run(src, buf)
                src = buf
            self.kernels[-1].run(src, out)


class Pipeline:
    """An ordered list of image operations with their parameters.

    Parameters
    ----------
    steps : iterable
        Each step is an operation name (``"sobel"``), a ``(name, params)``
        pair (``("median", {"n": 2})``), a ``{"op": name, "params": {...}}``
        dict, or a :class:`Step`. Names are the keys of
        :data:`~fauna_nb.image.operations.OPERATIONS`: ``greyscale``, ``hue``,
        ``brighten``, ``threshold``, ``transfer``, ``equalize``, ``clahe``,
        ``normalise``, ``mean``, ``median``, ``gaussian``, ``sobel``,
        ``canny`` (function names such as ``"median_smooth"`` are accepted).
        Parameters are the keyword arguments of the matching function.

    Notes
    -----
    Input frames are ``(h, w, 3)`` RGB or ``(h, w)`` grey, uint8 or float32.
    The output shape and dtype follow from the steps (see
    :meth:`output_spec`): greyscale and smoothing keep uint8, edge maps and
    hue are float32 in ``[0, 1]`` of shape ``(h, w)``. Parameter values are
    checked against the frame when a frame size is first seen.

    Examples
    --------
    >>> p = Pipeline([("greyscale", {"method": "max"}), ("median", {"n": 1}), ("sobel", {})])
    >>> Pipeline.from_json(p.to_json()) == p
    True
    """

    def __init__(self, steps=()):
        if isinstance(steps, (str, Step, Mapping)):
            raise TypeError("steps must be a list of steps, not a single step")
        self._steps = tuple(_as_step(s) for s in steps)
        self._plans: OrderedDict = OrderedDict()
        self._plans_lock = threading.Lock()

    # -- the list of steps ----------------------------------------------------------------
    @property
    def steps(self) -> tuple[Step, ...]:
        """The steps in order."""
        return self._steps

    def __len__(self) -> int:
        return len(self._steps)

    def __iter__(self):
        return iter(self._steps)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return Pipeline(self._steps[index])
        return self._steps[index]

    def __eq__(self, other) -> bool:
        return isinstance(other, Pipeline) and self._steps == other._steps

    def __hash__(self):
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    def __repr__(self) -> str:
        return f"Pipeline([{', '.join(repr(s) for s in self._steps)}])"

    def then(self, op, **params) -> Pipeline:
        """A new pipeline with one more step at the end."""
        return Pipeline(self._steps + (Step.create(op, params),))

    # -- serialisation -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain-data form: ``{"format", "version", "steps": [{"op", "params"}, ...]}``."""
        return {"format": _FORMAT, "version": _VERSION, "steps": [s.to_dict() for s in self._steps]}

    def to_state(self) -> tuple[dict, dict]:
        """:meth:`to_dict` and no arrays (the project file's protocol)."""
        return self.to_dict(), {}

    @classmethod
    def from_state(cls, meta: dict, arrays=None) -> Pipeline:
        """Inverse of :meth:`to_state`."""
        return cls.from_dict(meta)

    @classmethod
    def from_dict(cls, data) -> Pipeline:
        """Inverse of :meth:`to_dict` (also accepts a bare list of steps)."""
        if isinstance(data, (list, tuple)):
            return cls(data)
        if not isinstance(data, Mapping):
            raise TypeError(f"expected a dict from Pipeline.to_dict(), got {type(data).__name__}")
        if data.get("format", _FORMAT) != _FORMAT:
            raise ValueError(f"not a pipeline: format is {data.get('format')!r}, not {_FORMAT!r}")
        version = data.get("version", _VERSION)
        if version != _VERSION:
            raise ValueError(f"unsupported pipeline version {version!r} (this reader: {_VERSION})")
        if "steps" not in data:
            raise ValueError("a pipeline dict needs a 'steps' list")
        return cls(data["steps"])

    def to_json(self, indent: int | None = None) -> str:
        """The pipeline as JSON text (see :meth:`to_dict`)."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> Pipeline:
        """Inverse of :meth:`to_json`."""
        if not isinstance(text, (str, bytes)):
            raise TypeError(f"expected JSON text, got {type(text).__name__}")
        return cls.from_dict(json.loads(text))

    # -- applying -------------------------------------------------------------------------------
    def _plan(self, shape: tuple, dtype: np.dtype) -> _Plan:
        key = (tuple(shape), np.dtype(dtype).str)
        with self._plans_lock:
            plan = self._plans.get(key)
            if plan is not None:
                self._plans.move_to_end(key)
                return plan
        kernels = []
        s, d = tuple(shape), np.dtype(dtype)
        for k, step in enumerate(self._steps):
            try:
                kernel = OPERATIONS[step.op].make(s, d, **step.params)
            except (TypeError, ValueError) as err:
                raise type(err)(
                    f"pipeline step {k} ({step.op}) cannot take a {s} {d} image: {err}"
                ) from None
            kernels.append(kernel)
            s, d = tuple(kernel.out_shape), np.dtype(kernel.out_dtype)
        plan = _Plan(kernels)
        with self._plans_lock:
            self._plans[key] = plan
            while len(self._plans) > _MAX_PLANS:
                self._plans.popitem(last=False)
        return plan

    def output_spec(self, shape, dtype=np.uint8) -> tuple[tuple[int, ...], np.dtype]:
        """Output ``(shape, dtype)`` for an input of ``shape`` and ``dtype``.

        Raises ``ValueError``/``TypeError`` if some step cannot take its input.
        """
        if not self._steps:
            return tuple(shape), np.dtype(dtype)
        last = self._plan(tuple(shape), np.dtype(dtype)).kernels[-1]
        return tuple(last.out_shape), np.dtype(last.out_dtype)

    def apply(self, image, *, out=None) -> np.ndarray:
        """Run the pipeline on one image.

        Parameters
        ----------
        image : numpy.ndarray
            ``(h, w, 3)`` RGB or ``(h, w)`` grey, uint8 or float32.
        out : numpy.ndarray, optional
            Array of the output shape and dtype (see :meth:`output_spec`) to
            write into; must not share memory with ``image``.

        Returns
        -------
        numpy.ndarray
            A new array (or ``out``); e.g. ``(h, w)`` float32 in ``[0, 1]``
            for :func:`edge_pipeline`. The input is not modified.
        """
        image = check_image(image, "Pipeline.apply")
        if not self._steps:
            copy = Kernel(image.shape, image.dtype, lambda s, d: np.copyto(d, s))
            return run_kernel(copy, image, out, "Pipeline.apply")
        plan = self._plan(image.shape, image.dtype)
        last = plan.kernels[-1]
        shim = Kernel(last.out_shape, last.out_dtype, plan.run)
        return run_kernel(shim, image, out, "Pipeline.apply")

    __call__ = apply

    def on(self, video, *, cache_mb: float = 128):
        """This pipeline applied lazily to every frame of ``video``, with a cache.

        Parameters
        ----------
        video : VideoSource, numpy.ndarray or sequence of frames
            Frames: an open video, an in-memory array, or any ``len()``/``[i]``
            sequence of images (see :func:`fauna_nb.image.processed.as_video`).
            Not a path: open (and close) it with ``open_video`` yourself.
        cache_mb : float, default 128
            Memory budget of the processed-frame cache in MiB.

        Returns
        -------
        ProcessedVideo
            ``pv[i]`` is ``self.apply(video[i])``, computed on first access.
        """
        from fauna_nb.image.processed import ProcessedVideo

        return ProcessedVideo(video, self, cache_mb=cache_mb)

    def preview(self, video, frames=3) -> np.ndarray:
        """Apply the pipeline to a few frames, to check its settings.

        Parameters
        ----------
        video : VideoSource, numpy.ndarray or sequence of frames
            Frames to sample from.
        frames : int or sequence of int, default 3
            How many frames, spread evenly from first to last
            (``round(linspace(0, n - 1, frames))``), or explicit indices.

        Returns
        -------
        numpy.ndarray
            ``(k, *output_shape)`` stack of outputs, in the order of the indices.
        """
        from fauna_nb.image.processed import as_video, frame_indices

        video = as_video(video)
        indices = frame_indices(len(video), frames)
        return np.stack([self.apply(video[i]) for i in indices])

    def run(self, video, frames=None, *, progress: bool = True, out=None) -> np.ndarray:
        """Apply the pipeline to a whole clip (or chosen frames), with a progress bar.

        Parameters
        ----------
        video : VideoSource, numpy.ndarray or sequence of frames
            The frames.
        frames : sequence of int, optional
            Frame indices to process, default all in order. Increasing indices
            read the video sequentially at decoder speed.
        progress : bool, default True
            Show a ``tqdm.auto`` bar (a widget in notebooks).
        out : array_like, optional
            Where to write, ``(k, *output_shape)`` of the output dtype (e.g. a
            ``numpy.memmap`` or an h5py dataset for clips bigger than memory).

        Returns
        -------
        numpy.ndarray
            ``(k, *output_shape)`` outputs (``out`` if given). For a whole clip
            of float32 edge maps that is ``4 * n * h * w`` bytes.
        """
        from tqdm.auto import tqdm

        from fauna_nb.image.processed import as_video, check_frame_index

        video = as_video(video)
        if frames is None:
            indices = range(len(video))
        else:
            indices = [check_frame_index(i, len(video)) for i in frames]
        first = video[indices[0] if len(indices) else 0]
        shape, dtype = self.output_spec(first.shape, first.dtype)
        if out is None:
            out = np.empty((len(indices), *shape), dtype)
        elif tuple(out.shape) != (len(indices), *shape):
            raise ValueError(f"out must have shape {(len(indices), *shape)}, got {out.shape}")
        direct = isinstance(out, np.ndarray) and out.dtype == dtype and out.flags.c_contiguous
        scratch = None if direct else np.empty(shape, dtype)
        for k, i in enumerate(tqdm(indices, disable=not progress, desc="frames", unit="frame")):
            if direct:
                self.apply(video[i], out=out[k])
            else:
                out[k] = self.apply(video[i], out=scratch)
        return out

    def show(self, video, frames=3, *, figsize_per_frame: float = 3.0):
        """Plot a preview: chosen frames (top row) and their outputs (bottom row).

        Parameters
        ----------
        video : VideoSource, numpy.ndarray or sequence of frames
            Frames to sample from.
        frames : int or sequence of int, default 3
            As in :meth:`preview`.
        figsize_per_frame : float, default 3
            Width in inches of each column.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib.pyplot as plt

        from fauna_nb.image.processed import as_video, frame_indices

        video = as_video(video)
        indices = frame_indices(len(video), frames)
        aspect = video[indices[0]].shape[0] / video[indices[0]].shape[1]
        fig, axes = plt.subplots(2, len(indices), squeeze=False, figsize=(
            figsize_per_frame * len(indices), 2 * figsize_per_frame * aspect + 0.6))
        for col, i in enumerate(indices):
            result = self.apply(video[i])
            axes[0, col].imshow(video[i], cmap="gray" if video[i].ndim == 2 else None)
            axes[0, col].set_title(f"frame {i}")
            grey = result.ndim == 2
            axes[1, col].imshow(result, cmap="gray" if grey else None,
                                vmin=0, vmax=1 if result.dtype == np.float32 else 255)
            for ax in axes[:, col]:
                ax.set_axis_off()
        return fig


def edge_pipeline(median_passes: int = 1) -> Pipeline:
    """The paper's default preprocessing: greyscale (max of R, G, B) -> median 3x3 -> Sobel.

    Parameters
    ----------
    median_passes : int, default 1
        Median 3x3 passes (``>= 1``).

    Returns
    -------
    Pipeline
        Output ``(h, w)`` float32 in ``[0, 1]``: the larger absolute Sobel
        response per pixel, divided by the frame's greatest value.
    """
    return Pipeline([("greyscale", {"method": "max"}), ("median", {"n": median_passes}),
                     ("sobel", {})])


def hue_pipeline() -> Pipeline:
    """Hue for hue forces: output ``(h, w)`` float32 in ``[0, 1)`` (OpenCV's 0..179 / 180)."""
    return Pipeline([("hue", {})])
