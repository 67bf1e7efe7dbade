"""Image-space realism metrics: a test render against a reference render.

Every metric is a pure function in the manner of :mod:`skimage.metrics`::

    value = metric(image_true, image_test, *, options)

``image_true`` is the reference (e.g. the Torrance–Sparrow render), ``image_test`` the render being
judged. Both are **linear** (scene-referred, not gamma-encoded) HDR RGB images of shape ``(H, W, 3)``
with Rec. 709 / sRGB primaries and a D65 white — what the renderer writes before any tone map.
Where a per-pixel picture of the error is meaningful, a ``*_map`` twin returns it as an ``(H, W)``
float64 array; :func:`error_heatmap` turns such a map into a colour image and :func:`compare_images`
computes every metric at once.

=========================  ======  ===================================================  ===
metric                     better  computed on                                          map
=========================  ======  ===================================================  ===
:func:`rmse`               lower   linear RGB                                           yes
:func:`psnr`               higher  linear RGB, peak ``data_range``                      no
:func:`ssim`               higher  display-encoded sRGB (:func:`display_encode`)        yes
:func:`flip`               lower   linear RGB (HDR-FLIP) or display-encoded (LDR-FLIP)  yes
:func:`delta_e_ciede2000`  lower   CIELAB of linear RGB divided by the white level      yes
:func:`delta_e_itp`        lower   ICtCp of absolute luminance (1.0 = 100 cd/m²)        yes
=========================  ======  ===================================================  ===

Conventions
-----------
Input validation
    Each image must be array-like with a real numeric dtype, shape ``(H, W, 3)`` and only finite
    values; the two shapes must match. The perceptual metrics (SSIM, FLIP, both ΔE) also require
    non-negative values: radiance cannot be negative, and a renderer's out-of-gamut negatives must be
    clipped by the caller, visibly, not here. The first violated rule raises one
    :class:`~shadelab.errors.ShadelabError` naming the image and the rule.
Dtype policy
    Inputs of any real dtype (integers, float16, float32, float64) are converted to float64 and every
    metric is computed and reduced in float64. Integer images are taken as linear values, not as
    8-bit codes. The one exception is FLIP: its library computes in float32 internally (so FLIP
    values carry ~1e-7 relative rounding).
White level (``white``)
    SSIM, LDR-FLIP and CIEDE2000 need to know which linear value is "white". ``white`` is that value:
    linear RGB ``(white, white, white)`` is displayed as full white and has CIE L* = 100. By default
    it is the largest value in the reference, ``max(image_true)`` — the same peak :func:`psnr` uses by
    default — so no reference pixel clips. A bright, small specular highlight then darkens the rest
    of the picture; pass e.g. ``white=np.percentile(image_true, 99)`` to expose for the diffuse part.
    The **same** white divides both images, so a global brightness error stays an error.
Absolute luminance (``luminance_scale``)
    ΔE_ITP is defined on absolute luminance. ``luminance_scale`` is the luminance in cd/m² of linear
    value 1.0; the default 100 cd/m² is an SDR display's peak white, so a render whose lit diffuse
    surfaces sit near 1.0 is judged as seen on such a display.

References
----------
.. [Wang2004] Z. Wang, A. C. Bovik, H. R. Sheikh, E. P. Simoncelli, "Image quality assessment: from
   error visibility to structural similarity", IEEE Trans. Image Processing 13(4), 600–612, 2004.
.. [Andersson2020] P. Andersson, J. Nilsson, T. Akenine-Möller, M. Oskarsson, K. Åström,
   M. D. Fairchild, "FLIP: A Difference Evaluator for Alternating Images", Proc. ACM Comput. Graph.
   Interact. Tech. (HPG) 3(2), 15:1–15:23, 2020; HDR-FLIP: P. Andersson et al., "Visualizing Errors in
   Rendered High Dynamic Range Images", Eurographics Short Papers, 2021.
.. [Sharma2005] G. Sharma, W. Wu, E. N. Dalal, "The CIEDE2000 color-difference formula: Implementation
   notes, supplementary test data, and mathematical observations", Color Research & Application 30(1),
   21–30, 2005.
.. [BT2124] ITU-R BT.2124-0, "Objective metric for the assessment of the potential visibility of colour
   differences in television", 2019.
.. [BT2100] ITU-R BT.2100-2, "Image parameter values for high dynamic range television for use in
   production and international programme exchange", 2018 (PQ, LMS and ICtCp).
.. [BT2087] ITU-R BT.2087-0, "Colour conversion from Recommendation ITU-R BT.709 to Recommendation
   ITU-R BT.2020", 2015.
.. [IEC61966] IEC 61966-2-1:1999, "Multimedia systems and equipment – Colour measurement and
   management – Part 2-1: Default RGB colour space – sRGB".
"""

from __future__ import annotations

import os
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from skimage import color as skcolor
from skimage import metrics as skmetrics

from shadelab.errors import ShadelabError

# FLIP runs on its own copy of the OpenMP runtime, whose threads by default spin for a while when they
# wait: beside another busy process (the report runs two) they burnt a third of its CPU time. Sleeping
# instead costs a lone FLIP call nothing measurable. The runtime reads the policy once, when
# flip_evaluator loads it, so it is set for that import only (Numba's OpenMP runtime, loaded later, keeps
# its default: its threads' short spin is what makes a 1 ms kernel call scale); a value the user set stays.
_USER_WAIT_POLICY = os.environ.get("OMP_WAIT_POLICY")
if _USER_WAIT_POLICY is None:
    os.environ["OMP_WAIT_POLICY"] = "passive"
try:
    import flip_evaluator
finally:
    if _USER_WAIT_POLICY is None:
        os.environ.pop("OMP_WAIT_POLICY", None)

__all__ = [
    "HIGHER_IS_BETTER",
    "ICTCP_FROM_LMS_PQ",
    "LMS_FROM_REC2020",
    "REC2020_FROM_REC709",
    "XYZ_FROM_REC709",
    "compare_images",
    "delta_e_ciede2000",
    "delta_e_ciede2000_map",
    "delta_e_itp",
    "delta_e_itp_map",
    "display_encode",
    "error_heatmap",
    "flip",
    "flip_map",
    "linear_rgb_to_ictcp",
    "linear_rgb_to_lab",
    "psnr",
    "rmse",
    "rmse_map",
    "ssim",
    "ssim_map",
]

#: Metrics for which a larger value means a closer match; all others are errors (0 = identical).
HIGHER_IS_BETTER = frozenset({"psnr", "ssim"})


# ---------------------------------------------------------------------------------------------------
# Colour-space matrices, derived from the primaries the standards publish
# ---------------------------------------------------------------------------------------------------

_PRIMARIES_REC709 = ((0.640, 0.330), (0.300, 0.600), (0.150, 0.060))  # ITU-R BT.709-6
_PRIMARIES_REC2020 = ((0.708, 0.292), (0.170, 0.797), (0.131, 0.046))  # ITU-R BT.2020-2
_WHITE_D65_XY = (0.3127, 0.3290)  # D65 chromaticity as both recommendations give it


def _xyz_from_rgb(primaries, white_xyz) -> NDArray[np.float64]:
    """Matrix taking linear RGB with these xy ``primaries`` to XYZ, with RGB (1, 1, 1) -> ``white_xyz``."""
    p = np.array([[x / y, 1.0, (1.0 - x - y) / y] for x, y in primaries]).T  # columns: XYZ of R, G, B
    return p * np.linalg.solve(p, np.asarray(white_xyz, dtype=np.float64))


def _xyz_from_xy(xy) -> NDArray[np.float64]:
    x, y = xy
    return np.array([x / y, 1.0, (1.0 - x - y) / y])


#: Linear Rec. 709 / sRGB -> CIE XYZ, with the white normalised to scikit-image's D65 2° tristimulus
#: values (0.95047, 1, 1.08883) so that neutral RGB gets exactly a* = b* = 0 in
#: ``skimage.color.xyz2lab``. It agrees with the IEC 61966-2-1 matrix to within 2e-4 (the standard
#: rounds to four digits and uses the D65 chromaticity instead of the tabulated tristimulus values).
XYZ_FROM_REC709 = _xyz_from_rgb(
    _PRIMARIES_REC709, skcolor.xyz_tristimulus_values(illuminant="D65", observer="2")
)

#: Linear Rec. 709 -> linear Rec. 2020 (same D65 white), computed from the primaries; equals the
#: matrix printed in ITU-R BT.2087-0 to its four digits.
REC2020_FROM_REC709 = np.linalg.solve(
    _xyz_from_rgb(_PRIMARIES_REC2020, _xyz_from_xy(_WHITE_D65_XY)),
    _xyz_from_rgb(_PRIMARIES_REC709, _xyz_from_xy(_WHITE_D65_XY)),
)

#: Linear Rec. 2020 RGB -> LMS, ITU-R BT.2100-2 (exact integers over 4096).
LMS_FROM_REC2020 = np.array([[1688, 2146, 262], [683, 2951, 462], [99, 309, 3688]], dtype=np.float64) / 4096

#: PQ-encoded L'M'S' -> ICtCp, ITU-R BT.2100-2 (exact integers over 4096).
ICTCP_FROM_LMS_PQ = (
    np.array([[2048, 2048, 0], [6610, -13613, 7003], [17933, -17390, -543]], dtype=np.float64) / 4096
)

# PQ constants, ITU-R BT.2100-2 (SMPTE ST 2084).
_PQ_M1 = 2610 / 16384
_PQ_M2 = 2523 / 4096 * 128
_PQ_C1 = 3424 / 4096
_PQ_C2 = 2413 / 4096 * 32
_PQ_C3 = 2392 / 4096 * 32
_PQ_PEAK = 10000.0  # cd/m² at PQ code value 1


# ---------------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------------


def _as_image(name: str, image: ArrayLike) -> NDArray[np.float64]:
    """``image`` as a float64 (H, W, 3) array, or one ShadelabError that says what is wrong."""
    arr = np.asarray(image)
    if arr.dtype.kind not in "iuf":
        raise ShadelabError(f"{name} has dtype {arr.dtype}; an image must hold real numbers (int or float)")
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ShadelabError(f"{name} has shape {arr.shape}; an image must be (H, W, 3) linear RGB")
    arr = arr.astype(np.float64)
    bad = int(np.count_nonzero(~np.isfinite(arr)))
    if bad:
        raise ShadelabError(f"{name} holds {bad} non-finite values (NaN or inf); metrics need finite images")
    return arr


def _check_pair(
    image_true: ArrayLike, image_test: ArrayLike, *, nonnegative: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a reference/test pair (see the module's *Input validation*); return both as float64."""
    true = _as_image("image_true", image_true)
    test = _as_image("image_test", image_test)
    if true.shape != test.shape:
        raise ShadelabError(
            f"image_test has shape {test.shape} but image_true has {true.shape}; the shapes must match"
        )
    if nonnegative:
        for name, arr in (("image_true", true), ("image_test", test)):
            if arr.min() < 0.0:
                raise ShadelabError(
                    f"{name} has negative values (min {arr.min():.3g}); this metric needs radiance >= 0, "
                    "clip out-of-gamut values first"
                )
    return true, test


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0.0):
        raise ShadelabError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _white_level(true: NDArray[np.float64], white: float | None, name: str = "white") -> float:
    """The linear value shown as white: ``white`` if given, else the reference's maximum."""
    if white is not None:
        return _positive(name, white)
    peak = float(true.max())
    if peak <= 0.0:
        # A black reference has no brightness to normalise by: dividing by its max would be 0/0.
        raise ShadelabError(f"image_true is black (max {peak:g}), so it has no white level; pass {name}=")
    return peak


# ---------------------------------------------------------------------------------------------------
# Colour conversions
# ---------------------------------------------------------------------------------------------------


def display_encode(image: ArrayLike, *, white: float = 1.0) -> NDArray[np.float64]:
    r"""Linear RGB -> display-encoded sRGB in [0, 1]: expose, clip, apply the sRGB transfer curve.

    .. math::

        c = \mathrm{clip}(x / w, 0, 1), \qquad
        V = \begin{cases} 12.92\,c & c \le 0.0031308 \\ 1.055\,c^{1/2.4} - 0.055 & \text{otherwise}
        \end{cases}

    This is what a standard display shows for a render exposed so that linear ``white`` is peak white;
    values above ``white`` clip, as they would on the display. No filmic curve is applied, so the
    transform is exact and invertible below white.

    Parameters
    ----------
    image : array_like, shape (H, W, 3)
        Linear RGB, finite.
    white : float, optional
        Linear value mapped to display white, > 0. Default 1.0.

    Returns
    -------
    ndarray of float64, shape (H, W, 3)
        sRGB-encoded values in [0, 1].

    References
    ----------
    IEC 61966-2-1:1999 (sRGB).
    """
    c = np.clip(_as_image("image", image) / _positive("white", white), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055)


def linear_rgb_to_lab(image: ArrayLike, *, white: float = 1.0) -> NDArray[np.float64]:
    r"""Linear Rec. 709 RGB -> CIE 1976 L*a*b* (D65, 2° observer), with ``white`` as reference white.

    .. math::  \mathrm{XYZ} = M_{709}\,(x / w), \qquad \mathrm{Lab} = \mathrm{xyz2lab}(\mathrm{XYZ})

    ``M_709`` is :data:`XYZ_FROM_REC709`; the Lab step is :func:`skimage.color.xyz2lab`. Linear RGB
    ``(w, w, w)`` becomes L* = 100, a* = b* = 0; brighter values get L* > 100 (the CIELAB formulas are
    used as written beyond white, nothing is clipped).

    Parameters
    ----------
    image : array_like, shape (H, W, 3)
        Linear RGB, finite.
    white : float, optional
        Linear value of the reference white, > 0. Default 1.0.

    Returns
    -------
    ndarray of float64, shape (H, W, 3)
        L*, a*, b* on the last axis.
    """
    rgb = _as_image("image", image) / _positive("white", white)
    xyz = rgb @ XYZ_FROM_REC709.T
    return skcolor.xyz2lab(xyz, illuminant="D65", observer="2", channel_axis=-1)


def _pq_encode(luminance_cd_m2: NDArray[np.float64]) -> NDArray[np.float64]:
    """PQ inverse EOTF (BT.2100): absolute luminance in cd/m² -> non-linear signal."""
    y_m1 = (luminance_cd_m2 / _PQ_PEAK) ** _PQ_M1
    return ((_PQ_C1 + _PQ_C2 * y_m1) / (1.0 + _PQ_C3 * y_m1)) ** _PQ_M2


def linear_rgb_to_ictcp(image: ArrayLike, *, luminance_scale: float = 100.0) -> NDArray[np.float64]:
    r"""Linear Rec. 709 RGB -> ICtCp (BT.2100, PQ), with linear 1.0 = ``luminance_scale`` cd/m².

    .. math::

        \mathrm{RGB}_{2020} = M_{2087}\,\mathrm{RGB}_{709}\,s, \quad
        \mathrm{LMS} = M_{\mathrm{LMS}}\,\mathrm{RGB}_{2020}, \quad
        (I, C_T, C_P) = M_{\mathrm{ICtCp}}\;\mathrm{PQ}(\mathrm{LMS})

    with ``s = luminance_scale``, :data:`REC2020_FROM_REC709`, :data:`LMS_FROM_REC2020`,
    :data:`ICTCP_FROM_LMS_PQ` and ``PQ(F) = ((c1 + c2 Y^m1) / (1 + c3 Y^m1))^m2``, ``Y = F / 10000``.
    Luminances above 10 000 cd/m² (PQ's peak) are not clipped: the PQ formula is monotonic and is
    used as written beyond its peak.

    Parameters
    ----------
    image : array_like, shape (H, W, 3)
        Linear Rec. 709 RGB, finite, non-negative.
    luminance_scale : float, optional
        Luminance in cd/m² of linear value 1.0, > 0. Default 100.

    Returns
    -------
    ndarray of float64, shape (H, W, 3)
        I, Ct, Cp on the last axis.

    References
    ----------
    ITU-R BT.2100-2 (2018), PQ and ICtCp; ITU-R BT.2087-0 (2015).
    """
    rgb = _as_image("image", image)
    if rgb.min() < 0.0:
        # Negative LMS would make Y**m1 in the PQ curve NaN.
        raise ShadelabError("image has negative values; ICtCp needs linear RGB >= 0")
    lms = rgb @ (LMS_FROM_REC2020 @ REC2020_FROM_REC709).T * _positive("luminance_scale", luminance_scale)
    return _pq_encode(lms) @ ICTCP_FROM_LMS_PQ.T


# ---------------------------------------------------------------------------------------------------
# RMSE and PSNR
# ---------------------------------------------------------------------------------------------------


def rmse(image_true: ArrayLike, image_test: ArrayLike) -> float:
    r"""Root-mean-square error over all pixels and channels.

    .. math::  \mathrm{RMSE} = \sqrt{\frac{1}{3HW} \sum_{p, c} (x_{pc} - y_{pc})^2}

    Parameters
    ----------
    image_true, image_test : array_like, shape (H, W, 3)
        Reference and test render, linear RGB, finite.

    Returns
    -------
    float
        RMSE in the images' linear units; 0 for identical images.
    """
    true, test = _check_pair(image_true, image_test)
    return float(np.sqrt(np.mean((true - test) ** 2)))


def rmse_map(image_true: ArrayLike, image_test: ArrayLike) -> NDArray[np.float64]:
    r"""Per-pixel RMS error over the three channels, shape (H, W).

    .. math::  e_p = \sqrt{\tfrac{1}{3} \sum_c (x_{pc} - y_{pc})^2},
               \qquad \mathrm{RMSE} = \sqrt{\mathrm{mean}_p\, e_p^2}

    Note that :func:`rmse` is the root of the mean of ``e**2``, not the mean of ``e``.
    """
    true, test = _check_pair(image_true, image_test)
    return np.sqrt(np.mean((true - test) ** 2, axis=-1))


def psnr(image_true: ArrayLike, image_test: ArrayLike, *, data_range: float | None = None) -> float:
    r"""Peak signal-to-noise ratio in dB, as :func:`skimage.metrics.peak_signal_noise_ratio`.

    .. math::  \mathrm{PSNR} = 10 \log_{10} \frac{R^2}{\mathrm{MSE}}

    Parameters
    ----------
    image_true, image_test : array_like, shape (H, W, 3)
        Reference and test render, linear RGB, finite.
    data_range : float, optional
        Peak value ``R`` (> 0). Default: ``max(image_true)``. HDR images have no fixed range, so this
        is a choice: comparing PSNRs across scenes needs a fixed ``data_range``.

    Returns
    -------
    float
        PSNR in dB; ``inf`` for identical images.
    """
    true, test = _check_pair(image_true, image_test)
    peak = _white_level(true, data_range, name="data_range")
    mse = float(np.mean((true - test) ** 2))
    if mse == 0.0:
        return float("inf")  # identical images: R²/0; skimage also returns inf
    return float(10.0 * np.log10(peak * peak / mse))


# ---------------------------------------------------------------------------------------------------
# SSIM
# ---------------------------------------------------------------------------------------------------

_SSIM_SIGMA = 1.5  # Gaussian window of Wang et al. 2004
_SSIM_MIN_SIDE = 11  # skimage's window for sigma 1.5: 2*int(3.5*sigma + 0.5) + 1


def _ssim_full(image_true, image_test, white):
    true, test = _check_pair(image_true, image_test, nonnegative=True)
    if min(true.shape[:2]) < _SSIM_MIN_SIDE:
        raise ShadelabError(
            f"ssim needs images at least {_SSIM_MIN_SIDE}x{_SSIM_MIN_SIDE} (its Gaussian window), "
            f"got {true.shape[0]}x{true.shape[1]}"
        )
    w = _white_level(true, white)
    return skmetrics.structural_similarity(
        display_encode(true, white=w),
        display_encode(test, white=w),
        data_range=1.0,
        channel_axis=-1,
        gaussian_weights=True,
        sigma=_SSIM_SIGMA,
        use_sample_covariance=False,
        full=True,
    )


def ssim(image_true: ArrayLike, image_test: ArrayLike, *, white: float | None = None) -> float:
    r"""Mean structural similarity of the display-encoded images (Wang et al. 2004).

    .. math::

        \mathrm{SSIM}(x, y) = \frac{(2\mu_x\mu_y + C_1)(2\sigma_{xy} + C_2)}
                                   {(\mu_x^2 + \mu_y^2 + C_1)(\sigma_x^2 + \sigma_y^2 + C_2)},
        \quad C_1 = (0.01 L)^2,\ C_2 = (0.03 L)^2,\ L = 1

    SSIM was designed for display-encoded images, so both renders are first passed through
    :func:`display_encode` with the same ``white``; SSIM is then computed on each sRGB channel and
    averaged (``channel_axis=-1``) by :func:`skimage.metrics.structural_similarity`, with the
    settings of Wang et al.: an 11×11 Gaussian window with σ = 1.5 and population (not sample)
    covariances. The mean excludes the half-window border, as scikit-image does.

    Parameters
    ----------
    image_true, image_test : array_like, shape (H, W, 3)
        Reference and test render, linear RGB, finite, non-negative, H and W at least 11.
    white : float, optional
        Linear value displayed as white, > 0. Default ``max(image_true)``.

    Returns
    -------
    float
        Mean SSIM in [-1, 1]; 1 for identical images.

    References
    ----------
    .. [1] Wang, Bovik, Sheikh, Simoncelli, IEEE Trans. Image Processing 13(4), 2004.
    """
    return float(_ssim_full(image_true, image_test, white)[0])


def ssim_map(
    image_true: ArrayLike, image_test: ArrayLike, *, white: float | None = None
) -> NDArray[np.float64]:
    """Local SSIM index per pixel, averaged over the three channels, shape (H, W).

    This is a *similarity* (1 = identical); ``1 - ssim_map(...)`` is the error picture to pass to
    :func:`error_heatmap`. Options and conventions as :func:`ssim`.
    """
    return np.mean(_ssim_full(image_true, image_test, white)[1], axis=-1)


# ---------------------------------------------------------------------------------------------------
# FLIP
# ---------------------------------------------------------------------------------------------------

_FLIP_TONEMAPPERS = ("aces", "hable", "reinhard")


def set_flip_threads(n: int) -> bool:
    """Run FLIP on ``n`` OpenMP threads in this thread from now on: ``omp_set_num_threads`` of the OpenMP
    runtime that flip_evaluator loaded (its own copy, in its ``.libs`` folder). False, changing nothing,
    where that runtime is not found. The report's second process uses one: at its lower priority beside
    the report's busy process, a FLIP call lasts until its second thread gets a core (the quick report's
    realism comparison, its first work: 2.3–2.95 s on two threads, 1.9 s on one, with
    ``OMP_NUM_THREADS=1``, 2026-12-22)."""
    import ctypes
    from pathlib import Path

    libs = Path(flip_evaluator.__file__).resolve().parent.parent / "flip_evaluator.libs"
    for lib in sorted(libs.glob("libgomp*.so*")) if libs.is_dir() else ():
        try:
            ctypes.CDLL(str(lib)).omp_set_num_threads(int(n))
            return True
        except (OSError, AttributeError):
            continue
    return False


#: whether this process has called FLIP (:func:`flip_has_run`)
_flip_ran = False


def flip_has_run() -> bool:
    """Whether this process has called FLIP: its OpenMP runtime then holds threads that a forked child
    does not have, and FLIP in such a child waits for them for ever (the report forks its second process
    only before, :func:`shadelab.surfaces.report.side.start`)."""
    return _flip_ran


def _flip_eval(image_true, image_test, dynamic_range, white, ppd, tonemapper, exposure_range):
    """(error map (H, W) float64, mean, the parameters FLIP used) from flip_evaluator, with every input
    checked first.

    flip_evaluator ends the Python process (``sys.exit``/``exit``) on a bad option or an all-black
    HDR reference, so all of those are turned into ShadelabError here, before the call.
    """
    true, test = _check_pair(image_true, image_test, nonnegative=True)
    mode = str(dynamic_range).lower()
    params: dict = {}
    if ppd is not None:
        params["ppd"] = _positive("ppd", ppd)
    if mode == "hdr":
        tm = str(tonemapper).lower()
        if tm not in _FLIP_TONEMAPPERS:
            raise ShadelabError(f"unknown FLIP tonemapper {tonemapper!r}; use one of {_FLIP_TONEMAPPERS}")
        params["tonemapper"] = tm
        if exposure_range is not None:
            start, stop = (float(v) for v in exposure_range)
            if not (np.isfinite(start) and np.isfinite(stop) and start <= stop):
                raise ShadelabError(f"exposure_range must be finite (start, stop) with start <= stop, got "
                                    f"{tuple(exposure_range)!r}")
            params["startExposure"], params["stopExposure"] = start, stop
        elif true.max() == 0.0:
            # HDR-FLIP derives its exposure range from the reference's luminance; for a black
            # reference log2(.../0) makes start > stop and the library exits the process.
            raise ShadelabError("HDR-FLIP cannot pick exposures for a black image_true; pass exposure_range=")
        ref, tst, srgb = true, test, False
    elif mode == "ldr":
        w = _white_level(true, white)
        ref, tst, srgb = display_encode(true, white=w), display_encode(test, white=w), True
    else:
        raise ShadelabError(f"unknown dynamic_range {dynamic_range!r}; use 'hdr' or 'ldr'")
    global _flip_ran
    _flip_ran = True
    err, mean, used = flip_evaluator.evaluate(
        np.ascontiguousarray(ref, dtype=np.float32),
        np.ascontiguousarray(tst, dtype=np.float32),
        mode.upper(),
        inputsRGB=srgb,
        applyMagma=False,
        computeMeanError=True,
        parameters=params,
    )
    return np.asarray(err, dtype=np.float64)[..., 0], float(mean), used


def flip(
    image_true: ArrayLike,
    image_test: ArrayLike,
    *,
    dynamic_range: Literal["hdr", "ldr"] = "hdr",
    white: float | None = None,
    ppd: float | None = None,
    tonemapper: Literal["aces", "hable", "reinhard"] = "aces",
    exposure_range: tuple[float, float] | None = None,
) -> float:
    r"""Mean NVIDIA FLIP difference (Andersson et al. 2020), via the ``flip_evaluator`` package.

    FLIP models how a viewer flipping between the two images perceives their difference: colour
    differences after contrast-sensitivity filtering in a perceptual space, combined with a feature
    (edge and point) difference, giving a per-pixel error in [0, 1]. The value is the mean of the
    per-pixel error.

    ``dynamic_range="hdr"`` (default) runs HDR-FLIP on the linear images directly: it tone-maps both
    at a range of exposures chosen from the reference's luminance and keeps the per-pixel maximum
    LDR-FLIP error. ``"ldr"`` runs LDR-FLIP on :func:`display_encode` of both images with the same
    ``white`` (an exposed, clipped sRGB display image).

    Parameters
    ----------
    image_true, image_test : array_like, shape (H, W, 3)
        Reference and test render, linear RGB, finite, non-negative.
    dynamic_range : {'hdr', 'ldr'}, optional
        HDR-FLIP on linear values, or LDR-FLIP on display-encoded values. Default 'hdr'.
    white : float, optional
        LDR only: linear value displayed as white, > 0. Default ``max(image_true)``.
    ppd : float, optional
        Pixels per degree of visual angle. Default: FLIP's own, ≈67 (a 0.7 m wide 3840-pixel monitor
        seen from 0.7 m).
    tonemapper : {'aces', 'hable', 'reinhard'}, optional
        HDR only: tone map HDR-FLIP assumes. Default 'aces' (FLIP's default).
    exposure_range : (float, float), optional
        HDR only: start and stop exposure (stops, start <= stop). Default: chosen by FLIP from the
        reference; required when the reference is black.

    Returns
    -------
    float
        Mean FLIP error in [0, 1]; exactly 0 for identical images. Computed in float32 by the library.

    References
    ----------
    .. [1] Andersson et al., "FLIP: A Difference Evaluator for Alternating Images", HPG 2020.
    .. [2] Andersson et al., "Visualizing Errors in Rendered High Dynamic Range Images", EG 2021.
    """
    return _flip_eval(image_true, image_test, dynamic_range, white, ppd, tonemapper, exposure_range)[1]


def flip_map(
    image_true: ArrayLike,
    image_test: ArrayLike,
    *,
    dynamic_range: Literal["hdr", "ldr"] = "hdr",
    white: float | None = None,
    ppd: float | None = None,
    tonemapper: Literal["aces", "hable", "reinhard"] = "aces",
    exposure_range: tuple[float, float] | None = None,
) -> NDArray[np.float64]:
    """Per-pixel FLIP error in [0, 1], shape (H, W). Options and conventions as :func:`flip`."""
    return _flip_eval(image_true, image_test, dynamic_range, white, ppd, tonemapper, exposure_range)[0]


# ---------------------------------------------------------------------------------------------------
# Colour differences: CIEDE2000 and ΔE_ITP
# ---------------------------------------------------------------------------------------------------


def delta_e_ciede2000_map(
    image_true: ArrayLike, image_test: ArrayLike, *, white: float | None = None
) -> NDArray[np.float64]:
    """Per-pixel CIEDE2000 colour difference, shape (H, W). Conventions as :func:`delta_e_ciede2000`."""
    true, test = _check_pair(image_true, image_test, nonnegative=True)
    w = _white_level(true, white)
    return skcolor.deltaE_ciede2000(
        linear_rgb_to_lab(true, white=w), linear_rgb_to_lab(test, white=w), channel_axis=-1
    )


def delta_e_ciede2000(image_true: ArrayLike, image_test: ArrayLike, *, white: float | None = None) -> float:
    r"""Mean CIEDE2000 colour difference ΔE₀₀ (CIE 142-2001; Sharma et al. 2005).

    .. math::

        \Delta E_{00} = \sqrt{\Big(\frac{\Delta L'}{k_L S_L}\Big)^2 + \Big(\frac{\Delta C'}{k_C S_C}\Big)^2
                        + \Big(\frac{\Delta H'}{k_H S_H}\Big)^2
                        + R_T \frac{\Delta C'}{k_C S_C} \frac{\Delta H'}{k_H S_H}},
        \quad k_L = k_C = k_H = 1

    Both images are divided by the **same** white level and converted with
    :func:`linear_rgb_to_lab` (linear Rec. 709 -> XYZ -> CIELAB, D65, 2°); the difference per pixel is
    :func:`skimage.color.deltaE_ciede2000`. ΔE₀₀ ≈ 1 is about one just-noticeable difference.

    Parameters
    ----------
    image_true, image_test : array_like, shape (H, W, 3)
        Reference and test render, linear RGB, finite, non-negative.
    white : float, optional
        Linear value given L* = 100, > 0. Default ``max(image_true)``.

    Returns
    -------
    float
        Mean ΔE₀₀ over pixels; 0 for identical images.

    References
    ----------
    .. [1] Sharma, Wu, Dalal, Color Research & Application 30(1), 21–30, 2005.
    """
    return float(np.mean(delta_e_ciede2000_map(image_true, image_test, white=white)))


def delta_e_itp_map(
    image_true: ArrayLike, image_test: ArrayLike, *, luminance_scale: float = 100.0
) -> NDArray[np.float64]:
    """Per-pixel ΔE_ITP, shape (H, W). Conventions as :func:`delta_e_itp`."""
    true, test = _check_pair(image_true, image_test, nonnegative=True)
    d = linear_rgb_to_ictcp(true, luminance_scale=luminance_scale) - linear_rgb_to_ictcp(
        test, luminance_scale=luminance_scale
    )
    # BT.2124: T = 0.5 Ct (Ct is scaled by one half), P = Cp.
    return 720.0 * np.sqrt(d[..., 0] ** 2 + (0.5 * d[..., 1]) ** 2 + d[..., 2] ** 2)


def delta_e_itp(image_true: ArrayLike, image_test: ArrayLike, *, luminance_scale: float = 100.0) -> float:
    r"""Mean ΔE_ITP colour difference (ITU-R BT.2124-0, 2019) on absolute luminance.

    .. math::

        \Delta E_{ITP} = 720 \sqrt{\Delta I^2 + \Delta T^2 + \Delta P^2},
        \qquad T = 0.5\,C_T,\ P = C_P

    with I, Ct, Cp from :func:`linear_rgb_to_ictcp` (Rec. 709 -> Rec. 2020 -> LMS -> PQ -> ICtCp,
    BT.2100). ΔE_ITP = 1 is about one just-noticeable difference. Unlike CIEDE2000 it is an absolute
    metric: the same relative error is more visible on a brighter image, so ``luminance_scale``
    (cd/m² of linear 1.0) is part of the result.

    Parameters
    ----------
    image_true, image_test : array_like, shape (H, W, 3)
        Reference and test render, linear Rec. 709 RGB, finite, non-negative.
    luminance_scale : float, optional
        Luminance in cd/m² of linear value 1.0, > 0. Default 100 (an SDR display's peak white).

    Returns
    -------
    float
        Mean ΔE_ITP over pixels; 0 for identical images.

    References
    ----------
    .. [1] ITU-R BT.2124-0 (2019); ITU-R BT.2100-2 (2018).
    """
    return float(np.mean(delta_e_itp_map(image_true, image_test, luminance_scale=luminance_scale)))


# ---------------------------------------------------------------------------------------------------
# Pictures and summary
# ---------------------------------------------------------------------------------------------------


def error_heatmap(
    error_map: ArrayLike, *, vmax: float | None = None, cmap: str = "magma"
) -> NDArray[np.uint8]:
    """Colour picture of a per-pixel error map: 0 -> the colormap's low end, ``vmax`` -> its high end.

    Parameters
    ----------
    error_map : array_like, shape (H, W)
        Finite per-pixel errors (e.g. :func:`flip_map`). Values below 0 show as 0, above ``vmax`` as
        ``vmax``.
    vmax : float, optional
        Error shown at the top of the colormap, > 0. Default: the map's maximum (1 for an all-zero
        map). Fix it (e.g. ``vmax=1`` for FLIP) to compare pictures.
    cmap : str, optional
        A matplotlib colormap name. Default 'magma' (perceptually uniform, black at 0, as FLIP's).

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)
        sRGB colour image.
    """
    import matplotlib  # lazy: keeps `import shadelab.analysis` free of matplotlib's start-up cost

    err = np.asarray(error_map)
    if err.dtype.kind not in "iuf" or err.ndim != 2 or 0 in err.shape:
        raise ShadelabError(
            f"error_map has shape {err.shape} and dtype {err.dtype}; it must be a real (H, W) array"
        )
    err = err.astype(np.float64)
    if not np.all(np.isfinite(err)):
        raise ShadelabError("error_map holds non-finite values (NaN or inf)")
    if vmax is None:
        peak = float(err.max())
        top = peak if peak > 0.0 else 1.0  # all-zero map: any top works, avoid 0/0
    else:
        top = _positive("vmax", vmax)
    try:
        colormap = matplotlib.colormaps[cmap]
    except KeyError:
        raise ShadelabError(f"unknown colormap {cmap!r}; use a matplotlib name such as 'magma'") from None
    rgba = colormap(np.clip(err / top, 0.0, 1.0))
    return np.round(rgba[..., :3] * 255.0).astype(np.uint8)


def with_colorbar(heatmap: ArrayLike, vmax: float, label: str = "", *, cmap: str = "magma") -> NDArray[np.uint8]:
    """``heatmap`` (from :func:`error_heatmap` with this ``vmax``) with a colour bar underneath: the
    colormap from 0 to ``vmax`` with both ends and ``label`` written, so the picture carries its
    absolute scale (use one ``vmax`` for every map of a table)."""
    import matplotlib
    from PIL import Image, ImageDraw

    rgb = np.asarray(heatmap, dtype=np.uint8)
    h, w = rgb.shape[:2]
    bar_h, text_h = max(6, h // 24), 14
    ramp = matplotlib.colormaps[cmap](np.linspace(0.0, 1.0, w))[:, :3]
    bar = np.broadcast_to(np.round(ramp * 255).astype(np.uint8), (bar_h, w, 3))
    strip = Image.new("RGB", (w, text_h), (255, 255, 255))
    draw = ImageDraw.Draw(strip)
    draw.text((2, 1), "0", fill=(0, 0, 0))
    right = f"{vmax:g}"
    draw.text((max(0, w - 6 * len(right) - 2), 1), right, fill=(0, 0, 0))
    if label:
        draw.text((max(0, w // 2 - 3 * len(label)), 1), label, fill=(60, 60, 60))
    return np.concatenate([rgb, np.full((2, w, 3), 255, np.uint8), bar, np.asarray(strip)], axis=0)


def compare_images(
    image_true: ArrayLike,
    image_test: ArrayLike,
    *,
    white: float | None = None,
    luminance_scale: float = 100.0,
    return_flip_map: bool = False,
    mask: ArrayLike | None = None,
) -> dict[str, float] | tuple[dict[str, float], NDArray[np.float64]]:
    """All image metrics of a test render against a reference, with default options.

    Parameters
    ----------
    image_true, image_test : array_like, shape (H, W, 3)
        Reference and test render, linear RGB, finite, non-negative, H and W at least 11 (SSIM).
    white : float, optional
        Linear white level, used as PSNR's ``data_range`` and as the ``white`` of SSIM and CIEDE2000.
        Default ``max(image_true)``.
    luminance_scale : float, optional
        cd/m² of linear 1.0, for ΔE_ITP. Default 100.
    return_flip_map : bool, optional
        Also return the per-pixel FLIP map (:func:`flip_map`) of the same evaluation (FLIP is the
        most expensive metric; its mean is the mean of this map). Default False.
    mask : array_like of bool, shape (H, W), optional
        The pixels to measure (a G-buffer's coverage of the objects compared,
        :class:`shadelab.render.gbuffer.GBuffer`). The spatial metrics (FLIP, SSIM) are still
        evaluated on the whole images, so object edges see their neighbourhood; every metric is then
        the mean over the masked pixels only (PSNR from their MSE), so unchanged background and
        floor do not dilute the error. Default: every pixel. The white level defaults to the
        maximum of ``image_true`` over the mask.

    Returns
    -------
    dict of str to float
        Keys ``rmse, psnr, ssim, flip, delta_e_ciede2000, delta_e_itp`` in that order. Metrics named
        in :data:`HIGHER_IS_BETTER` grow as the images agree; the others are errors (0 = identical).
        FLIP is HDR-FLIP with its defaults.
    ndarray, shape (H, W)
        Only with ``return_flip_map``: the FLIP error map.
    """
    true, test = _check_pair(image_true, image_test, nonnegative=True)
    if mask is not None:
        return _compare_masked(true, test, mask, white, luminance_scale, return_flip_map)
    fmap, fmean, _ = _flip_eval(true, test, "hdr", None, None, "aces", None)
    metrics = {
        "rmse": rmse(true, test),
        "psnr": psnr(true, test, data_range=white),
        "ssim": ssim(true, test, white=white),
        "flip": fmean,
        "delta_e_ciede2000": delta_e_ciede2000(true, test, white=white),
        "delta_e_itp": delta_e_itp(true, test, luminance_scale=luminance_scale),
    }
    return (metrics, fmap) if return_flip_map else metrics


#: the margin (pixels) around a mask's bounding box within which every pixel of HDR-FLIP's map inside the
#: mask is decided, at FLIP's default 67 pixels per degree: its colour (CSF) filters reach
#: ⌈3·√(0.04/(2π²))·ppd⌉ = 10 pixels and its edge and point filters ⌈3·0.5·0.082·ppd⌉ = 9 [Andersson2020]
#: (§§ 3–4); two pixels more for safety. FLIP on the box then equals FLIP on the whole frame inside the
#: mask, given the whole frame's exposure range (test_image_metrics checks it to the bit)
FLIP_MARGIN = 12


class ObjectMaps:
    """The per-pixel HDR-FLIP and CIEDE2000 maps of test renders against one reference, over an object
    mask: the two maps whose means over the mask are the ``flip`` and ``delta_e_ciede2000`` of
    :func:`compare_images` with that mask (white level: the reference's maximum over the mask), for means
    and percentiles over the objects, as the report's comparisons take them.

    Both maps are computed on the mask's bounding box widened by :data:`FLIP_MARGIN` only, the same
    values inside the mask as on the whole frame, and are NaN outside that box. HDR-FLIP's exposure
    range depends on the whole reference (its maximum and median luminance): the first comparison runs on
    the whole frame and keeps the range FLIP chose, the next ones run on the box with it.
    ``maps = ObjectMaps(reference, mask); fmap, de = maps(test)``.
    """

    def __init__(self, image_true: ArrayLike, mask: ArrayLike):
        true, _ = _check_pair(image_true, image_true, nonnegative=True)
        m = np.asarray(mask, dtype=bool)
        if m.shape != true.shape[:2] or not m.any():
            raise ShadelabError(f"mask must have the images' shape {true.shape[:2]} and select a pixel")
        ys, xs = np.nonzero(m)
        self._true, self._mask = true, m
        self._box = (slice(max(0, ys.min() - FLIP_MARGIN), ys.max() + 1 + FLIP_MARGIN),
                     slice(max(0, xs.min() - FLIP_MARGIN), xs.max() + 1 + FLIP_MARGIN))
        self._white = _white_level(true[m][None], None)
        self._exposures: tuple[float, float] | None = None

    def __call__(self, image_test: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(flip_map, delta_e_map)`` of ``image_test``, each (H, W), NaN outside the mask's box."""
        true, test = _check_pair(self._true, image_test, nonnegative=True)
        box = self._box
        fmap = np.full(true.shape[:2], np.nan)
        if self._exposures is None:
            whole, _, used = _flip_eval(true, test, "hdr", None, None, "aces", None)
            self._exposures = (used["startExposure"], used["stopExposure"])
            fmap[box] = whole[box]
        else:
            fmap[box] = _flip_eval(true[box], test[box], "hdr", None, None, "aces", self._exposures)[0]
        de = np.full(true.shape[:2], np.nan)
        de[box] = delta_e_ciede2000_map(true[box], test[box], white=self._white)
        return fmap, de


def object_maps(image_true: ArrayLike, image_test: ArrayLike, mask: ArrayLike) -> tuple[NDArray, NDArray]:
    """The per-pixel HDR-FLIP and CIEDE2000 maps of one test render against a reference over ``mask``
    (:class:`ObjectMaps`; several tests against one reference: use that class, which is faster)."""
    return ObjectMaps(image_true, mask)(image_test)


def _compare_masked(true, test, mask, white, luminance_scale, return_flip_map):
    m = np.asarray(mask, dtype=bool)
    if m.shape != true.shape[:2]:
        raise ShadelabError(f"mask must have the images' shape {true.shape[:2]}, got {m.shape}")
    if not m.any():
        raise ShadelabError("mask selects no pixel")
    if white is None:
        white = _white_level(true[m][None], None)
    fmap = _flip_eval(true, test, "hdr", None, None, "aces", None)[0]
    mse = float(np.mean((true[m] - test[m]) ** 2))
    peak = _white_level(true, white, name="data_range")
    metrics = {
        "rmse": float(np.sqrt(mse)),
        "psnr": float("inf") if mse == 0.0 else float(10.0 * np.log10(peak * peak / mse)),
        "ssim": float(np.mean(ssim_map(true, test, white=white)[m])),
        "flip": float(np.mean(fmap[m])),
        "delta_e_ciede2000": float(np.mean(delta_e_ciede2000_map(true, test, white=white)[m])),
        "delta_e_itp": float(np.mean(delta_e_itp_map(true, test, luminance_scale=luminance_scale)[m])),
    }
    return (metrics, fmap) if return_flip_map else metrics
