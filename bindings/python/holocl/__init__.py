"""holocl: portable OpenCL kernels for Stochastic Light Field Holography, from Python.

The names and units are those of the C++ library (lib/include/holocl): SLM pitch in µm, f1 in mm, wavelengths in
nm, Fourier-plane pupil positions and diameters in mm, focus z in mm of SLM-space propagation. Images are
[channels, rows, cols]; light fields [view_rows, view_cols, channels, rows, cols]. A phase is [channels, rows, cols]
(one frame) or [frames, channels, rows, cols]: K frames shown in sequence, whose mean intensity the viewer sees.

Arrays go in as numpy arrays or DLPack tensors (torch CPU tensors), float32 or float64, C-contiguous; the dtype
chooses the precision of the computation. Results come back as numpy arrays (no copy), or as torch tensors
(torch.from_dlpack, no copy) when the main input was one.

Every function takes ``device=None``: the default device (``default_device()``: $HOLOCL_DEVICE, else the first
GPU, else the first CPU device), a ``Device``, or a filter string. Device work runs with the GIL released.
"""
from __future__ import annotations

import copy as _copy
import dataclasses as _dataclasses
import threading as _threading
from typing import Any, Callable, List, Optional, Sequence, Tuple, Union

from . import _holocl
from ._holocl import (  # noqa: F401  (re-exported API)
    DEFAULT_FOCUS_RANGE_MM,
    AdamSettings,
    ArgumentError,
    CalibrationResult,
    CaptureEntry,
    CaptureManifest,
    CaptureScore,
    Device,
    Error,
    EvalResult,
    EvalSettings,
    EyeboxChannel,
    EyeboxResult,
    FamilyStats,
    Image,
    ImageMetrics,
    IterationRecord,
    LightField,
    LightFieldGeometry,
    LossResult,
    Optics,
    OptimizeSettings,
    PhaseFile,
    Pupil,
    PupilResult,
    PupilSampler,
    SamplerSettings,
    Scene,
    SceneLayer,
    SpectralLine,
    Spectrum,
    Stat,
    Viewing,
    ViewWeight,
    all_families,
    auto_quantize,
    builtin_scenes,
    choose_focus_range,
    conform,
    describe_devices,
    eyebox,
    family_pupils,
    make_scene,
    max_frames,
    max_spectral_lines,
    parse_pupil,
    psnr_cap_db,
    psnr_from_mse,
    read_exr,
    read_lightfield,
    read_lightfield_info,
    read_phase_exr,
    registration_available,
    render_scene,
    resample_pixels,
    resample_views,
    view_name,
    view_weights,
    write_phase_exr,
)

__version__ = _holocl.__version__

# --- devices ---------------------------------------------------------------------------------------------------

_default_device: Optional[Device] = None
_default_lock = _threading.Lock()


def devices() -> List[Device]:
    """Every OpenCL device of every platform, in platform order."""
    return _holocl._devices()


def default_device() -> Device:
    """The device used when a call gets ``device=None`` (selected once: $HOLOCL_DEVICE, else GPU, else CPU)."""
    global _default_device
    with _default_lock:
        if _default_device is None:
            _default_device = Device.select("")
        return _default_device


def set_default_device(device: Union[Device, str, None]) -> None:
    """Sets the default device: a Device, a filter string, or None (select again on next use)."""
    global _default_device
    if device is not None and not isinstance(device, (Device, str)):
        raise TypeError(f"device: expected a holocl.Device, a filter string or None, got {type(device).__name__}")
    with _default_lock:
        _default_device = Device.select(device) if isinstance(device, str) else device


def _device(device: Union[Device, str, None]) -> Device:
    if device is None:
        return default_device()
    if isinstance(device, Device):
        return device
    if isinstance(device, str):
        return Device.select(device)
    raise TypeError(f"device: expected a holocl.Device, a filter string or None, got {type(device).__name__}")


# --- argument normalization -------------------------------------------------------------------------------------


def _is_torch(x: Any) -> bool:
    return type(x).__module__.split(".")[0] == "torch"


def _array(x: Any, name: str) -> Any:
    if _is_torch(x) and getattr(x, "requires_grad", False):
        raise ValueError(f"{name}: the tensor requires grad; pass {name}.detach()")
    return x


def _like(out: Any, like: Any) -> Any:
    """Returns numpy results as torch tensors (sharing memory) when the input was a torch tensor."""
    if _is_torch(like):
        import torch

        return torch.from_dlpack(out)
    return out


def _pupils(p: Any, name: str):
    """(list of Pupil, single): one Pupil or 'x=..,d=..' string, or a sequence of them."""
    if isinstance(p, Pupil):
        return [p], True
    if isinstance(p, str):
        return [parse_pupil(p, name)], True
    try:
        items = list(p)
    except TypeError:
        raise TypeError(
            f"{name}: expected a holocl.Pupil, a 'x=MM,y=MM,z=MM,d=MM' string or a sequence of them, "
            f"got {type(p).__name__}"
        ) from None
    out = []
    for i, q in enumerate(items):
        if isinstance(q, Pupil):
            out.append(q)
        elif isinstance(q, str):
            out.append(parse_pupil(q, f"{name}[{i}]"))
        else:
            raise TypeError(f"{name}[{i}]: expected a holocl.Pupil or a pupil string, got {type(q).__name__}")
    return out, False


def _scale(s: Any, name: str = "scale") -> List[float]:
    if hasattr(s, "tolist"):
        s = s.tolist()
    try:
        return [float(v) for v in s]
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a sequence of floats, one per channel, got {type(s).__name__}") from None


def _optics(optics: Optional[Optics], name: str = "optics") -> Optics:
    if optics is None:
        return Optics()
    if not isinstance(optics, Optics):
        raise TypeError(f"{name}: expected a holocl.Optics or None, got {type(optics).__name__}")
    return optics


def _frame(frame: Any, name: str = "frame") -> Optional[int]:
    if frame is None:
        return None
    if isinstance(frame, bool) or not hasattr(frame, "__index__"):
        raise TypeError(f"{name}: expected an integer frame index or None, got {type(frame).__name__}")
    return int(frame.__index__())


def _frames(frames: Any, name: str = "frames") -> int:
    if isinstance(frames, bool) or not hasattr(frames, "__index__"):
        raise TypeError(f"{name}: expected an integer number of frames, got {type(frames).__name__}")
    k = int(frames.__index__())
    if not 1 <= k <= max_frames:
        raise ValueError(f"{name}: expected 1 to {max_frames} frames, got {k}")
    return k


def _diameters(d: Any, name: str = "pupil_diameters"):
    if d is None:
        return None
    try:
        lo, hi = d
        return float(lo), float(hi)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected (min_mm, max_mm), two diameters in mm, got {d!r}") from None


def _lightfield(lf: Any, name: str = "lightfield") -> LightField:
    if isinstance(lf, LightField):
        return lf
    if isinstance(lf, str):
        return LightField.read(lf)
    raise TypeError(f"{name}: expected a holocl.LightField or a path, got {type(lf).__name__}")


# --- the coherent model -----------------------------------------------------------------------------------------


def view(phase, pupil, optics: Optional[Optics] = None, *, frame: Optional[int] = None, fft: str = "auto",
         device=None):
    """I = |IFFT(P·H·FFT(e^{iφ}))|² seen through `pupil` (one Pupil → [C, H, W]; a list of B → [B, C, H, W]).

    phase: [channels, rows, cols] radians, float32 or float64 (the precision of the computation), or
    [frames, channels, rows, cols]: K frames, whose mean intensity is shown (summed over the optics' spectral
    lines, if it has a spectrum). frame=k: frame k alone.
    optics: default holocl.Optics() (the C++ defaults).
    """
    o = _optics(optics)
    ps, single = _pupils(pupil, "pupil")
    out = _holocl._view(_device(device), _array(phase, "phase"), ps, single, o, fft, _frame(frame))
    return _like(out, phase)


def loss_and_gradient(phase, scale, pupils, targets, optics: Optional[Optics] = None, *, fft: str = "auto",
                      device=None) -> LossResult:
    """L = (1/B)·Σ_j mean_{c,x} (s_c·I_j − T_j)², ∂L/∂s and ∂L/∂φ (hand-written adjoint, 2B + 2 FFTs per channel).

    phase: [C, H, W], or [K, C, H, W] for K frames: I_j is then the mean intensity of the frames (each summed over
    the optics' spectral lines), (2B + 2)·K·M FFTs per channel, and grad_phase has the phase's shape.
    targets: [B, C, H, W] or a sequence of B [C, H, W] arrays, of the phase's dtype. Returns a LossResult whose
    grad_phase is a numpy array (a torch tensor when phase is one).
    """
    o = _optics(optics)
    ps, _ = _pupils(pupils, "pupils")
    if isinstance(targets, (list, tuple)):
        targets = [_array(t, f"targets[{j}]") for j, t in enumerate(targets)]
    else:
        targets = _array(targets, "targets")
    r = _holocl._loss_and_gradient(_device(device), _array(phase, "phase"), _scale(scale), ps, targets, o, fft)
    if _is_torch(phase):
        return _TorchLossResult(r.loss, list(r.grad_scale), list(r.pupil_loss), _like(r.grad_phase, phase),
                                r.pruned_pupils)
    return r


def view_vjp(phase, pupils, grad_images, optics: Optional[Optics] = None, *, fft: str = "auto", device=None):
    """∂L/∂φ = Σ_j (∂I_j/∂φ)ᵀ·∂L/∂I_j: the vector-Jacobian product of view() for any loss L of its images.

    phase: as view() ([C, H, W] or [K, C, H, W], float32 or float64); pupils: one Pupil (grad_images [C, H, W]) or
    a list of B (grad_images [B, C, H, W] or a sequence of B [C, H, W]), of the phase's dtype, finite. Returns
    ∂L/∂φ of the phase's shape and dtype (numpy; a torch tensor when phase is one). 2B + 2 FFTs per channel and
    mode. holocl.torch.view uses it as its backward.
    """
    o = _optics(optics)
    ps, single = _pupils(pupils, "pupils")
    if single and not isinstance(grad_images, (list, tuple)):
        grad_images = [grad_images]
    if isinstance(grad_images, (list, tuple)):
        grad_images = [_array(g, f"grad_images[{j}]") for j, g in enumerate(grad_images)]
    else:
        grad_images = _array(grad_images, "grad_images")
    out = _holocl._view_vjp(_device(device), _array(phase, "phase"), ps, grad_images, o, fft)
    return _like(out, phase)


@_dataclasses.dataclass
class _TorchLossResult:
    loss: float
    grad_scale: List[float]
    pupil_loss: List[float]
    grad_phase: Any
    pruned_pupils: int = 0


class Model(_holocl.Model):
    """The coherent model on one device for repeated use (C++ CoherentModel): set_phase(), then view(pupil).

    frames: K, the frames of the phases it takes ([K, C, H, W]; [C, H, W] for K = 1); view(pupil) shows their
    mean intensity, view(pupil, frame=k) frame k alone.
    """

    def __init__(self, optics: Optional[Optics] = None, precision: str = "float", fft: str = "auto", device=None,
                 *, frames: int = 1):
        super().__init__(_optics(optics), precision, fft, _device(device), _frames(frames))

    def view(self, pupil, frame: Optional[int] = None):
        return super().view(pupil, _frame(frame))

    def view_vjp(self, phase, pupils, grad_images):
        """∂L/∂φ given ∂L/∂I_j per pupil image (see holocl.view_vjp); keeps the phase for view(), as set_phase."""
        ps, single = _pupils(pupils, "pupils")
        if single and not isinstance(grad_images, (list, tuple)):
            grad_images = [grad_images]
        out = super().view_vjp(_array(phase, "phase"), ps, grad_images)
        return _like(out, phase)


# --- light fields -----------------------------------------------------------------------------------------------


class Refocuser(_holocl.Refocuser):
    """Pupil-weighted shift-and-add refocusing of one light field kept on the device (C++ Refocuser).

    optics: fit the light field to them (holocl.conform) and fill one channel per wavelength.
    """

    def __init__(self, lightfield, optics: Optional[Optics] = None, precision: str = "float",
                 border: str = "clamp", channels: int = 0, device=None):
        super().__init__(_lightfield(lightfield), optics, precision, border, channels, _device(device))


def refocus(lightfield, pupil, optics: Optional[Optics] = None, *, border: str = "clamp",
            precision: str = "float", device=None):
    """The target a pupil sees in a light field, as `holocl refocus` computes it ([C, H, W]; [B, C, H, W] for a list).

    optics: default the light field's own (the holocl.optics stored by `holocl scene`, else its grid, pitch and f1
    with the prototype's wavelengths); the light field is fitted to them (holocl.conform) first.
    """
    lf = _lightfield(lightfield)
    ps, single = _pupils(pupil, "pupil")
    if optics is not None and not isinstance(optics, Optics):
        raise TypeError(f"optics: expected a holocl.Optics or None, got {type(optics).__name__}")
    return _holocl._refocus(_device(device), lf, ps, single, optics, border, precision)


def scene(builtin: str, views, size=None, optics: Optional[Optics] = None, *, seed: int = 1,
          depth: float = 5.0) -> LightField:
    """A built-in procedural light field, as `holocl scene --builtin NAME --views N --size HxW` makes it.

    views: N (N×N) or (R, C). size: (rows, cols) of the light field; default the optics' SLM size.
    optics: default holocl.Optics(); its pitch, f1 and blue eyebox set the geometry. depth: z (mm) of 'plane'.
    The light field carries holocl.scene and holocl.optics attributes, as the CLI's file does.
    """
    if isinstance(views, int):
        vr = vc = views
    else:
        vr, vc = views
    if size is not None:
        size = (int(size[0]), int(size[1]))
    return _holocl.scene(builtin, vr, vc, size, optics, seed, float(depth))


def write_lightfield(path: str, lightfield: LightField, attributes: Optional[dict] = None,
                     compression: str = "none") -> None:
    """Writes a multi-part light-field EXR atomically (its attributes plus `attributes`)."""
    _lightfield(lightfield).write(path, attributes, compression)


def write_exr(path: str, image, channels: Optional[Sequence[str]] = None, attributes: Optional[dict] = None) -> None:
    """Writes a float32 EXR atomically: a holocl.Image, or an array [channels, rows, cols] with channel names
    (default R, G, B / Y / C<i>). attributes: str → str, float or list[float], added to the header."""
    if isinstance(image, Image):
        if channels is not None:
            raise ValueError("channels: a holocl.Image carries its own channel names")
        if attributes is not None:
            image = Image(image.data, image.channels, {**image.attributes, **attributes})
    else:
        image = Image(_array(image, "image"), list(channels) if channels is not None else None, attributes)
    _holocl._write_exr(path, image)


# --- display calibration (docs/calibration.md) -------------------------------------------------------------------

_DEFAULT_FIT = "zernike,zero-order,illumination,offset"


def probes(optics: Optics, out_dir: str, count: int = 12, grid: int = 3, foci_mm: Sequence[float] = (0.0, 10.0),
           soft: float = 0.125, seed: int = 1, png: bool = False, pattern: str = "random") -> CaptureManifest:
    """Writes `count` random probe phases and captures.json into out_dir (`holocl probes`): each probe through
    grid × grid pupils tiling the largest eyebox at each focus, soft-edged by `soft` of the diameter; the captures
    are named .png (16-bit) with png=True, else .exr. pattern="dots" also writes dots.exr and the manifest's
    registration shot, for calibrate(register=True)."""
    if pattern not in ("random", "dots"):
        raise ValueError(f"pattern: expected 'random' or 'dots', got {pattern!r}")
    return _holocl._write_probes(optics, out_dir, count, grid, list(foci_mm), soft, seed, png, pattern == "dots")


def capture(manifest: Union[CaptureManifest, str], optics: Optics, photons: float = 1000, read_noise: float = 2,
            bits: int = 12, full_well: float = 4, seed: int = 1, device: Union[Device, str, None] = None,
            warp: Optional[Sequence[float]] = None, camera_size: Optional[Tuple[int, int]] = None) -> None:
    """The simulated camera (`holocl capture`): renders every entry of the manifest through `optics`' display model
    with shot and read noise and a `bits`-bit ADC (full scale full_well × photons), writing the captures. warp: the
    camera's placement, model pixel (column, row) -> camera pixel, 6 affine or 9 homography numbers (row-major);
    camera_size: its (rows, cols), default the SLM's."""
    m = CaptureManifest.load(manifest) if isinstance(manifest, str) else manifest
    w = list(warp) if warp is not None else [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    rows, cols = camera_size if camera_size is not None else (0, 0)
    _holocl._simulate_captures(_device(device), optics, m, photons, read_noise, bits, full_well, seed, w, rows, cols)


def calibrate(manifest: Union[CaptureManifest, str, None] = None, optics: Optional[Optics] = None, *,
              capture: Optional[Callable[[Any, Pupil], Any]] = None, fit: str = _DEFAULT_FIT, max_noll: int = 15,
              holdout: float = 0.25, iterations: int = 300, saturation: float = 1.0, map_grid: int = 8,
              map_path: Optional[str] = None, progress: Optional[Callable[[int, int, float, float], None]] = None,
              count: int = 12, work_dir: Optional[str] = None, register: bool = False,
              start: str = "shifts") -> CalibrationResult:
    """Fits the display terms of `optics` (the nominal display) to camera captures (`holocl calibrate`).

    Either from a manifest (captures.json, or a CaptureManifest) whose images exist, or with a live camera:
    capture=fn, fn(phase, pupil) returning the image seen when the SLM shows `phase` ([C, H, W] float32 radians)
    and the camera sits at `pupil` ([C, H, W] or [H, W], the optics' channels, any exposure). Then `count` probes
    are written to work_dir (a temporary folder if None), fn is called once per entry, and the images are kept
    there beside the manifest. fit "…,map" also fits a map_grid × map_grid free-form Fourier map, written to
    map_path (default: fitted_map.exr beside the manifest). progress(channel, iteration, loss, held-out PSNR dB) is
    called every few iterations. register=True registers the captures onto the model grid from the manifest's dot
    capture (`holocl probes --pattern dots`; needs a holocl built with OpenCV) and takes captures of any one size.
    start="shifts" starts the Zernike terms from the captures' local image shifts, "nominal" from optics' values.
    Returns a CalibrationResult: .fitted (optics every function takes), held-out PSNRs, .json(), .write_png().
    """
    if optics is None:
        raise ValueError("optics: the nominal optics are required (the starting point and the terms not fitted)")
    if (manifest is None) == (capture is None):
        raise ValueError("expected a manifest or capture=fn, and not both")
    if start not in ("shifts", "nominal"):
        raise ValueError(f"start: expected 'shifts' or 'nominal', got {start!r}")
    if capture is not None:
        import numpy as _np

        work_dir = work_dir or __import__("tempfile").mkdtemp(prefix="holocl_calibrate_")
        m = probes(optics, work_dir, count=count)
        names = list(optics.channel_names)
        for i, e in enumerate(m.captures):
            phase = read_phase_exr(m.path_of(e.phase), optics).phase
            img = _np.asarray(capture(phase, e.pupil), dtype=_np.float32)
            if img.ndim == 2:
                img = img[None]
            if img.shape != (len(names), optics.rows, optics.cols):
                raise ValueError(f"capture: entry {i} returned shape {img.shape}; expected "
                                 f"{(len(names), optics.rows, optics.cols)} (channels {', '.join(names)})")
            write_exr(m.path_of(e.image), img, names)
    else:
        m = CaptureManifest.load(manifest) if isinstance(manifest, str) else manifest
    if map_path is None:  # beside the manifest
        map_path = m.path_of("fitted_map.exr")
    return _holocl._calibrate(m, optics, fit, max_noll, holdout, iterations, saturation, map_grid, map_path, register,
                              start == "shifts", progress)


# --- optimization and evaluation --------------------------------------------------------------------------------

_FLAT_SETTINGS = {
    "lr": ("phase_adam", "lr"),
    "lr_scale": ("scale_adam", "lr"),
    "d_min_frac": ("sampler", "d_min_frac"),
    "d_max_frac": ("sampler", "d_max_frac"),
    "z_min_mm": ("sampler", "z_min_mm"),
    "z_max_mm": ("sampler", "z_max_mm"),
    "eyebox_frac": ("sampler", "eyebox_frac"),
    "clamp_centres": ("sampler", "clamp_centres"),
}


def _settings(settings, kwargs: dict, cls, name: str):
    s = _copy.copy(settings) if settings is not None else cls()
    if not isinstance(s, cls):
        raise TypeError(f"settings: expected a holocl.{cls.__name__} or None, got {type(settings).__name__}")
    for key, value in kwargs.items():
        if cls is OptimizeSettings and key in _FLAT_SETTINGS:
            group, field = _FLAT_SETTINGS[key]
            sub = _copy.copy(getattr(s, group))
            setattr(sub, field, value)
            setattr(s, group, sub)
        elif not key.startswith("_") and hasattr(s, key) and not callable(getattr(s, key)):
            setattr(s, key, value)
        else:
            raise TypeError(f"{name}() got an unexpected keyword argument '{key}'")
    s.validate()
    return s


def _focus_range(lf: LightField, settings, kwargs: dict) -> dict:
    """The library's choose_focus_range, as `holocl optimize` applies it: a focus range given (z_min_mm/z_max_mm,
    or a settings object) wins, else the light field's depth_range_mm, else DEFAULT_FOCUS_RANGE_MM."""
    if settings is not None or "z_min_mm" in kwargs or "z_max_mm" in kwargs:
        return kwargs
    z_min, z_max, _ = choose_focus_range(None, lf.depth_range_mm)
    return {**kwargs, "z_min_mm": z_min, "z_max_mm": z_max}


class Optimizer(_holocl.Optimizer):
    """SLFH (or the focal-stack / STFT baseline) on a light field (C++ Optimizer).

    frames=K (a settings field) optimizes K phase patterns jointly against their mean intensity; phase() is then
    [K, C, H, W]. pupil_diameters=(min_mm, max_mm) sets the training pupils' diameter range in mm (as the CLI's
    --pupil-diameters; 0 < min ≤ max ≤ E_b) and, through OptimizeResult.evaluate, the random evaluation family's.

    run(callback=None) runs until the settings stop it, the callback returns False, or Ctrl-C (which stops
    cleanly: the state reached is kept and stop_reason is 'interrupted'). callback(record, scale) gets an
    IterationRecord (iteration, wall_s, loss, probe_psnr) and the per-channel scale after each iteration.

    quantize: 'auto' (the default without a settings object, as `holocl optimize --quantize auto`: 'soft' for a
    1- or 2-bit SLM, else 'none'; holocl.auto_quantize), or a name; with a settings object its own unless given.
    """

    def __init__(self, lightfield, optics: Optional[Optics] = None, settings: Optional[OptimizeSettings] = None,
                 *, border: str = "clamp", device=None, pupil_diameters=None, **kwargs):
        lf = _lightfield(lightfield)
        if "frames" in kwargs:
            kwargs["frames"] = _frames(kwargs["frames"])
        diameters = _diameters(pupil_diameters)
        if diameters is not None and ("d_min_frac" in kwargs or "d_max_frac" in kwargs):
            raise TypeError("pupil_diameters: give either pupil_diameters (mm) or d_min_frac/d_max_frac, not both")
        quantize = kwargs.pop("quantize", "auto" if settings is None else None)
        if quantize is not None and not isinstance(quantize, str):
            raise TypeError(f"quantize: expected 'auto' or a quantization name, got {type(quantize).__name__}")
        s = _settings(settings, _focus_range(lf, settings, kwargs), OptimizeSettings, "Optimizer")
        super().__init__(lf, optics, s, border, _device(device), diameters, quantize)


@_dataclasses.dataclass
class OptimizeResult:
    """What holocl.optimize returns."""

    phase: Any                  #: [channels, rows, cols] float32, wrapped to (−π, π]; [frames, ...] for K > 1
    scale: List[float]          #: learned per-channel intensity scale (shared by the frames)
    history: List[IterationRecord]
    stop_reason: str            #: 'iterations', 'time budget', 'plateau', 'callback' or 'interrupted'
    iterations: int             #: iterations done
    optimizer: Optimizer        #: to continue (run again), view, checkpoint
    frames: int = 1             #: K, the frames of phase
    optics: Optional[Optics] = None   #: the optics optimized for (with their spectrum)
    pupil_diameters_mm: Any = None    #: (min, max) diameter in mm of the training pupils
    device_bytes: int = 0       #: device memory held after the run (its peak; metrics.json's device_memory_bytes)

    @property
    def spectrum(self) -> Spectrum:
        """The optics' source spectrum (coherent unless the optics have one)."""
        return self.optics.spectrum

    def evaluate(self, lightfield, settings: Optional[EvalSettings] = None, **kwargs) -> EvalResult:
        """evaluate() of this phase (all its frames) and scale with the optimizer's optics. Without a settings
        object the evaluation is the run's, as `holocl optimize` builds it (Optimizer.evaluation_settings): the
        random family has the training pupils' diameters, every family lies in their viewing eyebox, and the focus
        range is theirs; keyword arguments set its fields."""
        if settings is None:
            settings = self.optimizer.evaluation_settings()
        return evaluate(self.phase, self.scale, lightfield, self.optics, settings, **kwargs)

    def evaluate_run(self, settings: Optional[EvalSettings] = None, *, views_png: Optional[str] = None,
                     **kwargs) -> EvalResult:
        """The final evaluation `holocl optimize` makes: the driven phase (phase.exr) through the optics'
        fringing, with the learned scale, over Optimizer.evaluation_settings() (keyword arguments set its fields,
        e.g. count, seed); views.png into views_png if given. metrics.json: write_metrics_json."""
        s = _settings(settings if settings is not None else self.optimizer.evaluation_settings(), kwargs,
                      EvalSettings, "evaluate_run")
        return self.optimizer.evaluate_run(s, views_png or "")

    def write_metrics_json(self, path: str, evaluation: EvalResult) -> None:
        """metrics.json as `holocl optimize` writes it, for this run and an evaluate_run() result."""
        self.optimizer.write_metrics_json(str(path), evaluation)


def optimize(lightfield, optics: Optional[Optics] = None, settings: Optional[OptimizeSettings] = None, *,
             callback: Optional[Callable[[IterationRecord, List[float]], Optional[bool]]] = None,
             border: str = "clamp", device=None, **kwargs) -> OptimizeResult:
    """Optimizes an SLM phase for a light field (a LightField or a path), as the C++ Optimizer does.

    settings: OptimizeSettings; keyword arguments set its fields (method, iterations, pupils, frames, seed,
    init_sigma, focal_planes, stft_filter_frac, time_budget_s, plateau, plateau_tol, probe_every, probe_pupils,
    precision, fft) and the shorthands lr, lr_scale, d_min_frac, d_max_frac, z_min_mm, z_max_mm,
    eyebox_frac (the viewing eyebox W/E_b of the training pupils, also used by result.evaluate()).
    quantize='auto' (the default without a settings object, as the CLI's): 'soft' for a 1- or 2-bit SLM, else
    'none'; or a name. result.evaluate_run() scores the run as `holocl optimize` does, write_metrics_json() writes
    its metrics.json.
    frames=K: K phase patterns optimized jointly against the mean of their intensities (result phase
    [K, C, H, W]). pupil_diameters=(min_mm, max_mm): the training pupils' diameters in mm, 0 < min ≤ max ≤ E_b
    (default E_b/8 to E_b/2), also used by result.evaluate() for the random family, as the CLI does.
    The focus range of the sampled pupils is the light field's depth_range_mm when it has one and neither a
    settings object nor z_min_mm/z_max_mm is given (as the CLI's --z-range default).
    optics: default the light field's own (see refocus). callback(record, scale) is called after each iteration;
    returning False stops. Ctrl-C stops cleanly and the result so far is returned (stop_reason 'interrupted').
    """
    opt = Optimizer(lightfield, optics, settings, border=border, device=device, **kwargs)
    opt.run(callback)
    return OptimizeResult(opt.phase(), list(opt.scale), list(opt.history), opt.stop_reason, opt.iteration, opt,
                          frames=opt.frames, optics=opt.optics, pupil_diameters_mm=tuple(opt.pupil_diameters_mm),
                          device_bytes=opt.device_bytes)


def evaluate(phase, scale, lightfield, optics: Optional[Optics] = None, settings: Optional[EvalSettings] = None,
             *, border: str = "clamp", fft: str = "auto", device=None, pupil_diameters=None,
             **kwargs) -> EvalResult:
    """PSNR/SSIM of the phase's views against the light field's refocused targets over the pupil families
    (varying_aperture, focal_stack, light_field, random), with the learned scale and the least-squares one.

    phase: [C, H, W] or [K, C, H, W] (K frames, scored by their mean intensity; EvalResult.frames says K).
    settings: EvalSettings; keyword arguments set its fields. The focus range is the light field's depth_range_mm
    unless settings or z_min_mm/z_max_mm are given, as in optimize(). pupil_diameters=(min_mm, max_mm): the
    random family's diameter range (the training range of optimize(pupil_diameters=)), 0 < min ≤ max ≤ E_b.
    """
    lf = _lightfield(lightfield)
    diameters = _diameters(pupil_diameters)
    s = _settings(settings, _focus_range(lf, settings, kwargs), EvalSettings, "evaluate")
    if optics is not None and not isinstance(optics, Optics):
        raise TypeError(f"optics: expected a holocl.Optics or None, got {type(optics).__name__}")
    if diameters is not None:
        sampler = SamplerSettings()
        sampler.set_diameters_mm(optics if optics is not None else lf.default_optics(), *diameters, "pupil_diameters")
        s.random_d_min_frac, s.random_d_max_frac = sampler.d_min_frac, sampler.d_max_frac
        s.validate()
    return _holocl._evaluate(_device(device), _array(phase, "phase"), _scale(scale), lf, optics, s, border, fft)


def compare(intensity, target, scale, *, device=None) -> ImageMetrics:
    """PSNR and SSIM of scale_c·intensity against target ([C, H, W], same dtype), both divided by the target's
    peak and clipped to [0, 1] (C++ Metrics::compare)."""
    return _holocl._compare(_device(device), _array(intensity, "intensity"), _array(target, "target"), _scale(scale))


def least_squares_scale(intensity, target, *, device=None) -> List[float]:
    """Per-channel s*_c = Σ I·T / Σ I² (0 for a black channel)."""
    return _holocl._least_squares_scale(_device(device), _array(intensity, "intensity"), _array(target, "target"))


__all__ = [n for n in dir() if not n.startswith("_") and n not in {"annotations", "Any", "Callable", "List",
                                                                     "Optional", "Sequence", "Union"}]
