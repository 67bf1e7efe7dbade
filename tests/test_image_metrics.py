"""Tests for shadelab.analysis.image_metrics.

Reference values come from (a) hand computation written out in the test, (b) the library each metric
is defined by, called directly here (scikit-image, flip_evaluator), or (c) published tables:
Sharma, Wu & Dalal 2005 (CIEDE2000 test data, table 1), IEC 61966-2-1 (sRGB matrix), ITU-R BT.2087
(Rec. 709 -> Rec. 2020 matrix) and the PQ curve of ITU-R BT.2100 (re-implemented independently here).
"""

import flip_evaluator
import matplotlib
import numpy as np
import pytest
from skimage import color as skcolor
from skimage import metrics as skmetrics

from shadelab.analysis import image_metrics as im
from shadelab.errors import ShadelabError


def _render_pair(h=32, w=40, seed=0):
    """A smooth, structured HDR 'render' (gradient + bright blob) and a perturbed version of it."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w] / max(h, w)
    base = np.stack([0.2 + 0.6 * x, 0.3 + 0.4 * y, 0.5 * (x + y)], axis=-1)
    blob = 3.0 * np.exp(-((x - 0.5) ** 2 + (y - 0.4) ** 2) / 0.01)[..., None]
    true = base + blob * np.array([1.0, 0.9, 0.8])
    test = np.clip(true * (1.0 + 0.05 * rng.standard_normal(true.shape)) + 0.02, 0.0, None)
    return true, test


def _srgb_oetf(c):
    """sRGB encoding of IEC 61966-2-1, written out independently of the module."""
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def _pq(nits):
    """PQ inverse EOTF of ITU-R BT.2100 / SMPTE ST 2084, from its published constants."""
    m1, m2 = 0.1593017578125, 78.84375
    c1, c2, c3 = 0.8359375, 18.8515625, 18.6875
    y = (np.asarray(nits, dtype=np.float64) / 10000.0) ** m1
    return ((c1 + c2 * y) / (1 + c3 * y)) ** m2


# --------------------------------------------------------------------------------------------------
# RMSE, PSNR
# --------------------------------------------------------------------------------------------------


def test_rmse_hand_value():
    true = np.zeros((2, 2, 3))
    test = np.zeros((2, 2, 3))
    test[0, 1] = [1.0, 2.0, -2.0]  # squared errors 1 + 4 + 4 = 9 over 12 samples
    assert im.rmse(true, test) == pytest.approx(np.sqrt(9 / 12), rel=1e-15)
    emap = im.rmse_map(true, test)
    assert emap.shape == (2, 2)
    np.testing.assert_allclose(emap, [[0.0, np.sqrt(3.0)], [0.0, 0.0]], rtol=1e-15)
    assert np.sqrt(np.mean(emap**2)) == pytest.approx(im.rmse(true, test), rel=1e-15)


def test_rmse_zero_for_identical_and_symmetric():
    true, test = _render_pair()
    assert im.rmse(true, true) == 0.0
    assert im.rmse(true, test) == pytest.approx(im.rmse(test, true), rel=1e-15)


@pytest.mark.parametrize("data_range", [None, 1.0, 4.0])
def test_psnr_matches_skimage(data_range):
    true, test = _render_pair()
    expected = skmetrics.peak_signal_noise_ratio(
        true, test, data_range=true.max() if data_range is None else data_range
    )
    assert im.psnr(true, test, data_range=data_range) == pytest.approx(expected, rel=1e-12)


def test_psnr_hand_value_and_identical():
    true = np.full((4, 4, 3), 2.0)
    test = true + 0.02  # MSE = 4e-4, peak 2 -> 10 log10(4 / 4e-4) = 40 dB
    assert im.psnr(true, test) == pytest.approx(40.0, rel=1e-12)
    assert im.psnr(true, true) == np.inf


def test_psnr_black_reference_needs_data_range():
    black = np.zeros((4, 4, 3))
    with pytest.raises(ShadelabError, match="data_range"):
        im.psnr(black, black + 0.1)
    assert im.psnr(black, black + 0.1, data_range=1.0) == pytest.approx(20.0, rel=1e-12)


# --------------------------------------------------------------------------------------------------
# display encoding and SSIM
# --------------------------------------------------------------------------------------------------


def test_display_encode_hand_values():
    x = np.array([[[0.0, 0.0031308, 0.5], [1.0, 2.0, 0.18]]])
    out = im.display_encode(x)
    expected = [[[0.0, 12.92 * 0.0031308, 1.055 * 0.5 ** (1 / 2.4) - 0.055], [1.0, 1.0, 0.46135612950044]]]
    np.testing.assert_allclose(out, expected, rtol=1e-12)
    # exposure: dividing by white=4 maps 2.0 to 0.5
    assert im.display_encode(np.full((1, 1, 3), 2.0), white=4.0)[0, 0, 0] == pytest.approx(expected[0][0][2])


@pytest.mark.parametrize("white", [None, 2.0])
def test_ssim_matches_skimage_on_encoded_images(white):
    true, test = _render_pair()
    w = true.max() if white is None else white
    kwargs = dict(
        data_range=1.0, channel_axis=-1, gaussian_weights=True, sigma=1.5, use_sample_covariance=False
    )
    expected, full = skmetrics.structural_similarity(
        _srgb_oetf(true / w), _srgb_oetf(test / w), full=True, **kwargs
    )
    assert im.ssim(true, test, white=white) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(im.ssim_map(true, test, white=white), full.mean(axis=-1), rtol=1e-12)
    assert 0.0 < expected < 1.0


def test_ssim_identical_is_one_and_small_image_raises():
    true, _ = _render_pair()
    assert im.ssim(true, true) == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ShadelabError, match="11x11"):
        im.ssim(true[:10], true[:10])


# --------------------------------------------------------------------------------------------------
# FLIP
# --------------------------------------------------------------------------------------------------


def test_flip_identical_is_exactly_zero():
    true, _ = _render_pair()
    assert im.flip(true, true) == 0.0
    assert im.flip(true, true, dynamic_range="ldr") == 0.0
    assert np.all(im.flip_map(true, true) == 0.0)


def test_flip_hdr_matches_flip_evaluator():
    true, test = _render_pair()
    emap, mean, _ = flip_evaluator.evaluate(
        true.astype(np.float32), test.astype(np.float32), "HDR", applyMagma=False
    )
    assert im.flip(true, test) == pytest.approx(mean, rel=1e-12)
    np.testing.assert_allclose(im.flip_map(true, test), emap[..., 0], rtol=1e-12)
    assert 0.0 < mean < 1.0


def test_flip_ldr_matches_flip_evaluator_on_encoded_images():
    true, test = _render_pair()
    w = true.max()
    _, mean, _ = flip_evaluator.evaluate(
        _srgb_oetf(true / w).astype(np.float32), _srgb_oetf(test / w).astype(np.float32), "LDR",
        applyMagma=False,
    )
    assert im.flip(true, test, dynamic_range="ldr") == pytest.approx(mean, rel=1e-6)


def test_flip_options_are_forwarded():
    true, test = _render_pair()
    params = {"ppd": 30.0, "tonemapper": "reinhard", "startExposure": -2.0, "stopExposure": 1.0}
    _, mean, _ = flip_evaluator.evaluate(
        true.astype(np.float32), test.astype(np.float32), "HDR", applyMagma=False, parameters=params
    )
    got = im.flip(true, test, ppd=30.0, tonemapper="Reinhard", exposure_range=(-2.0, 1.0))
    assert got == pytest.approx(mean, rel=1e-12)
    assert got != pytest.approx(im.flip(true, test), rel=1e-3)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dynamic_range": "sdr"}, "dynamic_range"),
        ({"tonemapper": "filmic"}, "tonemapper"),
        ({"ppd": 0.0}, "ppd"),
        ({"exposure_range": (1.0, -1.0)}, "exposure_range"),
    ],
)
def test_flip_bad_options_raise_instead_of_exiting(kwargs, match):
    true, test = _render_pair()
    with pytest.raises(ShadelabError, match=match):
        im.flip(true, test, **kwargs)


def test_flip_black_reference():
    black = np.zeros((16, 16, 3))
    # flip_evaluator would end the process here; we raise instead and accept an explicit range.
    with pytest.raises(ShadelabError, match="exposure_range"):
        im.flip(black, black + 1.0)
    assert im.flip(black, black, exposure_range=(-2.0, 2.0)) == 0.0
    assert im.flip(black, black + 1.0, exposure_range=(-2.0, 2.0)) > 0.5


# --------------------------------------------------------------------------------------------------
# CIEDE2000
# --------------------------------------------------------------------------------------------------

# Sharma, Wu & Dalal 2005, table 1: L1 a1 b1 L2 a2 b2 ΔE00. Rows 7–27 and 29–34 (pairs 1–6 and 28
# are outside the sRGB gamut, i.e. need negative linear RGB, which the image metrics reject).
SHARMA_2005 = np.array(
    [
        [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
        [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
        [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
        [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
        [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
        [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
        [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
        [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
        [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
        [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
        [60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644],
        [63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630],
        [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
        [22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373],
        [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
        [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
        [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
        [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
        [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
    ]
)


def _linear_rgb_from_lab(lab):
    """Invert the documented Lab path: Lab -> XYZ (skimage, D65 2°) -> linear RGB (XYZ_FROM_REC709)."""
    xyz = skcolor.lab2xyz(lab, illuminant="D65", observer="2")
    return xyz @ np.linalg.inv(im.XYZ_FROM_REC709).T


def test_ciede2000_sharma_2005_table_through_the_image_path():
    true = _linear_rgb_from_lab(SHARMA_2005[None, :, 0:3])  # (1, 27, 3) images
    test = _linear_rgb_from_lab(SHARMA_2005[None, :, 3:6])
    assert true.min() >= 0.0 and test.min() >= 0.0
    np.testing.assert_allclose(im.linear_rgb_to_lab(true), SHARMA_2005[None, :, 0:3], atol=1e-9)
    emap = im.delta_e_ciede2000_map(true, test, white=1.0)[0]
    # pairs 4 and 8 sit exactly at |Δh′| = 180°, where the mean hue h̄′ jumps by 180° (Sharma, Wu & Dalal
    # 2005 list each beside its neighbour for that reason): the round trip through RGB moves their Lab by
    # ~1e-12, which may take each to either side (which one depends on the platform's last-bit rounding),
    # the table's value or its neighbour's: 7.1792 or 7.2195, 4.8045 or 4.7461. Every other pair: exact.
    for i, sides in ((3, (7.1792, 7.2195)), (7, (4.8045, 4.7461))):
        assert min(abs(emap[i] - v) for v in sides) <= 1e-4, (i, emap[i])
    others = ~np.isin(np.arange(len(SHARMA_2005)), (3, 7))
    np.testing.assert_allclose(emap[others], SHARMA_2005[others, 6], atol=1e-4)  # the table prints 4 decimals
    assert im.delta_e_ciede2000(true, test, white=1.0) == pytest.approx(emap.mean(), rel=1e-12)


def test_xyz_matrix_matches_iec_61966_and_white_is_neutral():
    iec = [[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]
    # 2e-4: IEC rounds to four digits and normalises to the D65 chromaticity, we to skimage's D65 XYZ
    np.testing.assert_allclose(im.XYZ_FROM_REC709, iec, atol=2e-4)
    lab = im.linear_rgb_to_lab(np.array([[[1.0, 1.0, 1.0], [0.18, 0.18, 0.18], [3.0, 3.0, 3.0]]]), white=1.0)
    np.testing.assert_allclose(lab[0, :, 1:], 0.0, atol=1e-9)  # neutral -> a* = b* = 0
    assert lab[0, 0, 0] == pytest.approx(100.0, abs=1e-9)
    assert lab[0, 1, 0] == pytest.approx(116 * 0.18 ** (1 / 3) - 16, abs=1e-9)


def test_ciede2000_white_normalisation():
    true, test = _render_pair()
    value = im.delta_e_ciede2000(true, test)
    assert value > 0.0
    assert im.delta_e_ciede2000(true, true) == 0.0
    # the default white is max(image_true), so a common exposure change leaves ΔE00 unchanged
    assert im.delta_e_ciede2000(8.0 * true, 8.0 * test) == pytest.approx(value, rel=1e-12)
    assert im.delta_e_ciede2000(true, test, white=true.max()) == pytest.approx(value, rel=1e-15)


# --------------------------------------------------------------------------------------------------
# ΔE_ITP
# --------------------------------------------------------------------------------------------------


def test_pq_matches_published_code_values():
    # BT.2100 / ST 2084 anchors: 100 cd/m² -> 0.5081, 1000 cd/m² -> 0.7518, 10000 cd/m² -> 1
    grey = np.array([[[1.0, 1.0, 1.0], [10.0, 10.0, 10.0], [100.0, 100.0, 100.0]]])
    ictcp = im.linear_rgb_to_ictcp(grey, luminance_scale=100.0)
    np.testing.assert_allclose(ictcp[0, :, 0], [0.5081, 0.7518, 1.0], atol=1e-4)
    np.testing.assert_allclose(ictcp[0, :, 1:], 0.0, atol=1e-12)  # grey has no chroma


def test_rec2020_matrix_matches_bt2087():
    bt2087 = [[0.6274, 0.3293, 0.0433], [0.0691, 0.9195, 0.0114], [0.0164, 0.0880, 0.8956]]
    np.testing.assert_allclose(im.REC2020_FROM_REC709, bt2087, atol=5e-5)


@pytest.mark.parametrize("scale", [100.0, 1000.0])
def test_delta_e_itp_grey_step_hand_value(scale):
    # Grey stays grey through Rec.2020 and LMS (rows sum to 1), so Ct = Cp = 0 and
    # ΔE_ITP = 720 |I1 - I2| = 720 |PQ(Y1) - PQ(Y2)|.
    true = np.full((4, 4, 3), 0.5)
    test = np.full((4, 4, 3), 0.25)
    expected = 720.0 * abs(_pq(0.5 * scale) - _pq(0.25 * scale))
    assert im.delta_e_itp(true, test, luminance_scale=scale) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(im.delta_e_itp_map(true, test, luminance_scale=scale), expected, rtol=1e-12)


def test_delta_e_itp_zero_positive_and_absolute():
    true, test = _render_pair()
    assert im.delta_e_itp(true, true) == 0.0
    value = im.delta_e_itp(true, test)
    assert value > 0.0
    # absolute metric: the same relative error is a different ΔE_ITP at another luminance
    assert im.delta_e_itp(true, test, luminance_scale=1000.0) != pytest.approx(value, rel=1e-3)


def test_delta_e_itp_colour_pair_independent_path():
    # Independent ICtCp: BT.2087's printed 709->2020 matrix, BT.2100's integer LMS and ICtCp matrices,
    # the PQ curve above; 1.0 linear = 100 cd/m². rel 1e-3 covers BT.2087's four-digit rounding.
    m2020 = np.array([[0.6274, 0.3293, 0.0433], [0.0691, 0.9195, 0.0114], [0.0164, 0.0880, 0.8956]])
    mlms = np.array([[1688, 2146, 262], [683, 2951, 462], [99, 309, 3688]]) / 4096
    mitp = np.array([[2048, 2048, 0], [6610, -13613, 7003], [17933, -17390, -543]]) / 4096

    def ictcp(rgb709):
        return mitp @ _pq(100.0 * (mlms @ (m2020 @ np.asarray(rgb709))))

    c1, c2 = [0.5, 0.2, 0.2], [0.2, 0.2, 0.5]
    d = ictcp(c1) - ictcp(c2)
    expected = 720.0 * np.sqrt(d[0] ** 2 + (0.5 * d[1]) ** 2 + d[2] ** 2)  # BT.2124: T = Ct / 2
    assert abs(d[1]) > 0.01 and abs(d[2]) > 0.01  # a real chroma difference, both axes
    got = im.delta_e_itp(np.full((2, 2, 3), c1), np.full((2, 2, 3), c2))
    assert got == pytest.approx(expected, rel=1e-3)
    np.testing.assert_allclose(im.linear_rgb_to_ictcp(np.full((1, 1, 3), c1))[0, 0], ictcp(c1), rtol=1e-3)


# --------------------------------------------------------------------------------------------------
# heat map and summary
# --------------------------------------------------------------------------------------------------


def test_error_heatmap_colours():
    emap = np.array([[0.0, 0.5], [1.0, 2.0]])
    pic = im.error_heatmap(emap, vmax=1.0)
    assert pic.dtype == np.uint8 and pic.shape == (2, 2, 3)
    magma = matplotlib.colormaps["magma"]
    np.testing.assert_array_equal(pic[0, 0], np.round(np.array(magma(0.0)[:3]) * 255))
    np.testing.assert_array_equal(pic[0, 1], np.round(np.array(magma(0.5)[:3]) * 255))
    np.testing.assert_array_equal(pic[1, 0], np.round(np.array(magma(1.0)[:3]) * 255))
    np.testing.assert_array_equal(pic[1, 1], pic[1, 0])  # above vmax clips to the top
    # default vmax is the map's max
    np.testing.assert_array_equal(im.error_heatmap(emap)[1, 1], pic[1, 0])
    viridis = im.error_heatmap(np.zeros((3, 3)), cmap="viridis")
    expected = np.round(np.array(matplotlib.colormaps["viridis"](0.0)[:3]) * 255)
    np.testing.assert_array_equal(viridis[1, 1], expected)


@pytest.mark.parametrize(
    "emap, kwargs",
    [(np.zeros((2, 2, 3)), {}), (np.array([[np.nan]]), {}), (np.zeros((2, 2)), {"cmap": "nope"})],
)
def test_error_heatmap_bad_input(emap, kwargs):
    with pytest.raises(ShadelabError):
        im.error_heatmap(emap, **kwargs)


def test_compare_images_equals_each_metric():
    true, test = _render_pair()
    result = im.compare_images(true, test)
    assert list(result) == ["rmse", "psnr", "ssim", "flip", "delta_e_ciede2000", "delta_e_itp"]
    assert result["rmse"] == im.rmse(true, test)
    assert result["psnr"] == im.psnr(true, test)
    assert result["ssim"] == im.ssim(true, test)
    assert result["flip"] == im.flip(true, test)
    assert result["delta_e_ciede2000"] == im.delta_e_ciede2000(true, test)
    assert result["delta_e_itp"] == im.delta_e_itp(true, test)
    assert all(isinstance(v, float) for v in result.values())
    again, fmap = im.compare_images(true, test, return_flip_map=True)
    assert again == result
    assert np.array_equal(fmap, im.flip_map(true, test)) and fmap.mean() == pytest.approx(result["flip"], rel=1e-6)
    same = im.compare_images(true, true)
    assert same == {"rmse": 0.0, "psnr": np.inf, "ssim": pytest.approx(1.0, abs=1e-12), "flip": 0.0,
                    "delta_e_ciede2000": 0.0, "delta_e_itp": 0.0}
    assert set(im.HIGHER_IS_BETTER) <= set(result)


# --------------------------------------------------------------------------------------------------
# validation and dtype policy
# --------------------------------------------------------------------------------------------------

METRICS = [im.rmse, im.rmse_map, im.psnr, im.ssim, im.ssim_map, im.flip, im.flip_map, im.delta_e_ciede2000,
           im.delta_e_ciede2000_map, im.delta_e_itp, im.delta_e_itp_map, im.compare_images]
GOOD = np.full((16, 16, 3), 0.5)


def _with(value, index=(3, 4, 1)):
    bad = GOOD.copy()
    bad[index] = value
    return bad


@pytest.mark.parametrize(
    "image_test, match",
    [
        (np.full((16, 15, 3), 0.5), "shapes must match"),
        (np.full((16, 16), 0.5), r"\(H, W, 3\)"),
        (np.full((16, 16, 4), 0.5), r"\(H, W, 3\)"),
        (np.full((1, 16, 16, 3), 0.5), r"\(H, W, 3\)"),
        (_with(np.nan), "non-finite"),
        (_with(np.inf), "non-finite"),
        (np.full((16, 16, 3), "a"), "dtype"),
        (GOOD.astype(np.complex128), "dtype"),
    ],
    ids=["mismatch", "2d", "4ch", "4d", "nan", "inf", "str", "complex"],
)
@pytest.mark.parametrize("metric", METRICS, ids=lambda f: f.__name__)
def test_invalid_inputs_raise_shadelab_error(metric, image_test, match):
    with pytest.raises(ShadelabError, match=match):
        metric(GOOD, image_test)


@pytest.mark.parametrize("metric", [m for m in METRICS if m not in (im.rmse, im.rmse_map, im.psnr)],
                         ids=lambda f: f.__name__)
def test_perceptual_metrics_reject_negative_radiance(metric):
    with pytest.raises(ShadelabError, match="negative"):
        metric(GOOD, _with(-0.1))


def test_nan_in_reference_names_the_reference():
    with pytest.raises(ShadelabError, match="image_true holds 1 non-finite"):
        im.rmse(_with(np.nan), GOOD)


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.int64, np.uint8])
def test_dtypes_are_computed_in_float64(dtype):
    true = np.arange(16 * 16 * 3).reshape(16, 16, 3) % 7
    test = (true + np.arange(3)) % 5
    t, s = true.astype(dtype), test.astype(dtype)
    for metric in (im.rmse, im.psnr, im.delta_e_ciede2000, im.delta_e_itp):
        reference = metric(true.astype(np.float64), test.astype(np.float64))
        assert metric(t, s) == pytest.approx(reference, rel=1e-12)
    assert im.rmse_map(t, s).dtype == np.float64


def test_object_maps_are_the_masked_comparison_without_its_other_metrics():
    rng = np.random.default_rng(7)
    ref = rng.uniform(0.0, 2.0, (40, 60, 3))
    test = ref * rng.uniform(0.9, 1.1, ref.shape)
    mask = np.zeros((40, 60), bool)
    mask[5:30, 10:45] = True
    ref[~mask] *= 3.0  # the white level is the maximum over the mask, not over the frame
    fmap, demap = im.object_maps(ref, test, mask)
    whole = im.compare_images(ref, test, mask=mask)
    assert np.mean(fmap[mask]) == whole["flip"]
    assert np.mean(demap[mask]) == whole["delta_e_ciede2000"]
    # the maps cover the mask's box widened by FLIP's margin: here rows 0..41 (all), columns 0..56
    box = np.zeros((40, 60), bool)
    box[:, :45 + im.FLIP_MARGIN] = True
    np.testing.assert_array_equal(demap[box], im.delta_e_ciede2000_map(ref, test, white=ref[mask].max())[box])
    assert np.isnan(demap[~box]).all() and np.isnan(fmap[~box]).all() and not np.isnan(fmap[box]).any()
    with pytest.raises(ShadelabError, match="select a pixel"):
        im.object_maps(ref, test, np.zeros((40, 60), bool))


def test_object_maps_on_the_box_equal_flip_on_the_whole_frame():
    # after its first comparison (the whole frame), ObjectMaps evaluates FLIP on the mask's box with the
    # whole frame's exposure range: inside the mask, bit for bit the whole frame's map (flip_evaluator)
    rng = np.random.default_rng(3)
    h, w = 120, 200
    y, x = np.mgrid[0:h, 0:w]
    ref = 0.05 + 0.02 * rng.random((h, w, 3))  # a dim, noisy background
    mask = np.zeros((h, w), bool)
    for cy, cx, r in ((40, 60, 18), (70, 130, 25)):
        disc = (y - cy) ** 2 + (x - cx) ** 2 < r * r
        mask |= disc
        glint = 8.0 * np.exp(-((y[disc] - cy + 5) ** 2 + (x[disc] - cx) ** 2) / 20.0)
        ref[disc] = rng.uniform(0.2, 0.6, 3) + glint[:, None]
    maps = im.ObjectMaps(ref, mask)
    for k in range(3):
        test = ref * rng.uniform(0.85, 1.15, ref.shape) + 0.01 * k
        fmap, demap = maps(test)
        emap = flip_evaluator.evaluate(ref.astype(np.float32), test.astype(np.float32), "HDR",
                                       applyMagma=False)[0][..., 0]
        np.testing.assert_array_equal(fmap[mask], emap[mask])
        np.testing.assert_array_equal(demap[mask], im.delta_e_ciede2000_map(ref, test, white=ref[mask].max())[mask])
    # a narrower margin than FLIP's filters would not give the same values
    ys, xs = np.nonzero(mask)
    narrow = (slice(ys.min() - 6, ys.max() + 7), slice(xs.min() - 6, xs.max() + 7))
    _, _, used = flip_evaluator.evaluate(ref.astype(np.float32), test.astype(np.float32), "HDR", applyMagma=False)
    near = im.flip_map(ref[narrow], test[narrow], exposure_range=(used["startExposure"], used["stopExposure"]))
    assert np.abs(near[mask[narrow]] - emap[mask]).max() > 1e-4


def test_flip_on_one_thread_gives_the_same_map():
    """The report's second process runs FLIP on one OpenMP thread (image_metrics.set_flip_threads): the
    same error map as on the default threads, bit for bit."""
    import subprocess
    import sys

    script = """
import numpy as np
from shadelab.analysis import image_metrics as im
rng = np.random.default_rng(3)
a = rng.random((40, 56, 3)) * 2.0
b = np.clip(a + rng.normal(scale=0.05, size=a.shape), 0.0, None)
m0 = im.flip_map(a, b)
assert im.set_flip_threads(1)
m1 = im.flip_map(a, b)
assert np.array_equal(m0, m1), np.abs(m0 - m1).max()
import ctypes, flip_evaluator
from pathlib import Path
lib = sorted((Path(flip_evaluator.__file__).resolve().parent.parent / "flip_evaluator.libs").glob("libgomp*.so*"))[0]
assert ctypes.CDLL(str(lib)).omp_get_max_threads() == 1
print("OK")
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "OK", proc.stderr
