# SPDX-License-Identifier: Apache-2.0
"""The Python module: equal to the C++ library, every dtype and layout, every error,
the GIL released while denoising, cancellation, and the version and build. Run by ctest with pytest;
SPECDEN_CLI and SPECDEN_TEST_DATA come from CMake."""
import hashlib
import os
import subprocess
import tempfile
import threading
import time

import numpy as np
import OpenImageIO as oiio
import pytest

import specden

DATA = os.environ["SPECDEN_TEST_DATA"]
CLI = os.environ["SPECDEN_CLI"]
FIXTURE = os.path.join(DATA, "glass64_spp0016.exr")


def channels(path, names):
    buf = oiio.ImageBuf(path)
    spec = buf.spec()
    idx = [spec.channelindex(n) for n in names]
    assert min(idx) >= 0, (path, names)
    pixels = buf.get_pixels(oiio.FLOAT)
    return np.ascontiguousarray(pixels[..., idx])


@pytest.fixture(scope="module")
def inputs():
    return {
        "color": channels(FIXTURE, ["R", "G", "B"]),
        "albedo": channels(FIXTURE, ["Albedo.R", "Albedo.G", "Albedo.B"]),
        "normal": channels(FIXTURE, ["Ns.X", "Ns.Y", "Ns.Z"]),
        "depth": channels(FIXTURE, ["P.Z"])[..., 0],
    }


@pytest.fixture(scope="module")
def merged(inputs):
    return specden.denoise(**inputs, precision="fp32")


def command_rgb(denoise):
    """RGB of the command's result for the fixture, with `denoise` as the --denoise step."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.exr")
        # The command has its own sanitizer runtime in the sanitizer build: no preload.
        env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
        subprocess.run([CLI, FIXTURE, denoise, "-o:datatype=float", out], check=True, capture_output=True, env=env)
        return channels(out, ["R", "G", "B"])


def test_equals_the_cpp_library_on_the_fixture(inputs, merged):
    # Without variance given, the Python call runs the model without it.
    want = command_rgb("--denoise:precision=fp32:varmodel=none")
    assert merged.dtype == np.float32 and merged.shape == inputs["color"].shape
    np.testing.assert_array_equal(merged, want)
    assert np.abs(merged - inputs["color"]).mean() > 1e-3  # it denoised


def test_grey_stays_grey_and_symmetric_can_be_turned_off(inputs):
    grey = dict(inputs)
    y = inputs["color"] @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    grey["color"] = np.repeat(y[..., None], 3, axis=2)
    grey["albedo"] = np.repeat(inputs["albedo"].mean(axis=2, keepdims=True), 3, axis=2)
    for symmetric in (None, False):  # the default (the rotation average) and one pass (the grey gate)
        out = specden.denoise(**grey, mode="srd", precision="fp32", symmetric=symmetric)
        spread = (out.max(axis=2) - out.min(axis=2)) / np.maximum(np.abs(out.mean(axis=2)), 1e-3)
        assert spread.max() < 1e-4
    # On a coloured input the option changes the result: one pass, not the average of three.
    averaged = specden.denoise(**inputs, mode="srd", precision="fp32")
    one_pass = specden.denoise(**inputs, mode="srd", precision="fp32", symmetric=False)
    assert np.abs(averaged - one_pass).mean() > 1e-3 * np.abs(averaged).mean()


def test_anchor_is_on_by_default_and_can_be_turned_off(inputs):
    default = specden.denoise(**inputs, precision="fp32")
    np.testing.assert_array_equal(default, command_rgb("--denoise:precision=fp32"))
    off = specden.denoise(**inputs, precision="fp32", anchor=False)
    np.testing.assert_array_equal(off, command_rgb("--denoise:precision=fp32:anchor=0"))
    assert np.abs(default - off).max() > 0
    # On this glass crop it takes the output closer to the two references' mean
    # (tonemapped squared error 0.0049 -> 0.0045).
    refs = [channels(os.path.join(DATA, name), ["R", "G", "B"]) for name in ("glass64_ref.exr", "glass64_ref_b.exr")]
    def tonemapped(x):
        x = np.maximum(x, 0)
        return (x / (1 + x)) ** (1 / 2.2)
    truth = tonemapped(0.5 * (refs[0] + refs[1]))
    error = {name: np.mean((tonemapped(x) - truth) ** 2) for name, x in (("on", default), ("off", off))}
    assert error["on"] < 0.95 * error["off"], error


def test_variance_with_spp_equals_the_command_on_the_whole_file(inputs):
    variance = channels(FIXTURE, ["Variance.R", "Variance.G", "Variance.B"])
    with pytest.raises(ValueError, match="spp"):
        specden.denoise(**inputs, variance=variance)
    got = specden.denoise(**inputs, variance=variance, spp=16, precision="fp32")
    # The command finds Variance.* and samplesPerPixel in the file itself.
    np.testing.assert_array_equal(got, command_rgb("--denoise:precision=fp32"))


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64])
@pytest.mark.parametrize("layout", ["C", "F", "strided", "reversed", "rgba-view"])
def test_every_dtype_and_layout_gives_the_same_result(inputs, dtype, layout):
    def arrange(a):
        a = a.astype(dtype)
        want = np.ascontiguousarray(a)
        if layout == "F":
            a = np.asfortranarray(a)
        elif layout == "strided":  # every other column of a wider array
            wide = np.zeros((a.shape[0], a.shape[1] * 2) + a.shape[2:], dtype)
            wide[:, ::2] = a
            a = wide[:, ::2]
        elif layout == "reversed":  # negative strides: a flipped view of flipped data
            a = np.ascontiguousarray(a[::-1])[::-1]
        elif layout == "rgba-view" and a.ndim == 3:  # the first 3 channels of 4
            four = np.zeros(a.shape[:2] + (4,), dtype)
            four[..., :3] = a
            a = four[..., :3]
        return a, want
    arranged, contiguous = zip(*(arrange(inputs[k]) for k in ("color", "albedo", "normal", "depth")))
    got = specden.denoise(*arranged, precision="fp32")
    want = specden.denoise(*contiguous, precision="fp32")
    np.testing.assert_array_equal(got, want)
    if dtype == np.float32:
        np.testing.assert_array_equal(got, specden.denoise(**inputs, precision="fp32"))


def test_alpha_is_passed_through(inputs, merged):
    alpha = np.linspace(0, 1, inputs["color"].size // 3, dtype=np.float32).reshape(inputs["color"].shape[:2])
    rgba = np.dstack([inputs["color"], alpha])
    out = specden.denoise(rgba, inputs["albedo"], inputs["normal"], inputs["depth"], precision="fp32")
    assert out.shape == rgba.shape
    np.testing.assert_array_equal(out[..., 3], alpha)
    np.testing.assert_array_equal(out[..., :3], merged)


def test_a_denoiser_runs_many_frames_and_modes_differ(inputs, merged):
    d = specden.Denoiser(precision="fp32")
    assert d.inputs == ["albedo", "normal", "depth"]
    for _ in range(2):
        np.testing.assert_array_equal(d.run(**inputs), merged)
    mc = specden.Denoiser(mode="mc", precision="fp32")
    assert mc.inputs == []
    assert np.abs(mc.run(inputs["color"]) - merged).max() > 0


def test_the_default_runs_on_colour_alone_and_on_colour_with_albedo(inputs, merged):
    d = specden.Denoiser(precision="fp32")
    assert d.required_inputs == []
    assert specden.Denoiser(mode="srd").required_inputs == ["albedo", "normal", "depth"]
    colour_only = d.run(inputs["color"])
    with_albedo = d.run(inputs["color"], inputs["albedo"])
    # Three models, three results, each denoised (each nearer its own mean than the input).
    assert np.abs(colour_only - merged).max() > 0 and np.abs(with_albedo - colour_only).max() > 0
    for out in (colour_only, with_albedo):
        assert np.isfinite(out).all()
        assert np.abs(out - inputs["color"]).mean() > 1e-3


def test_wrong_shapes_dtypes_and_sizes_raise_value_error_naming_the_argument(inputs):
    c, a, n, z = inputs["color"], inputs["albedo"], inputs["normal"], inputs["depth"]
    cases = [
        (dict(color=c[..., :2], albedo=a, normal=n, depth=z), r"color: expected 3 or 4 channels, got shape \(64, 64, 2\)"),
        (dict(color=c[0], albedo=a, normal=n, depth=z), r"color: expected an H x W x C array, got shape \(64, 3\)"),
        (dict(color=c.astype(np.int32), albedo=a, normal=n, depth=z), r"color: dtype int32"),
        (dict(color=c, albedo=a[:32], normal=n, depth=z), r"albedo: shape \(32, 64, 3\) does not match the colour image's 64 x 64"),
        (dict(color=c, albedo=a, normal=n[..., :1], depth=z), r"normal: expected 3 channels, got shape \(64, 64, 1\)"),
        (dict(color=c, albedo=a, normal=n, depth=np.dstack([z, z])), r"depth: expected 1 channels, got shape \(64, 64, 2\)"),
        (dict(color=c[:0], albedo=a[:0], normal=n[:0], depth=z[:0]), r"color: empty image"),
        (dict(color=c, mode="srd"), r"also need albedo, normal, depth"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            specden.denoise(**kwargs)


def test_library_errors_raise_specden_error_with_its_message(inputs):
    assert issubclass(specden.Error, RuntimeError)
    with pytest.raises(specden.Error, match='unknown mode "bogus"'):
        specden.denoise(inputs["color"], mode="bogus")
    with pytest.raises(specden.Error, match="no/such/model.safetensors"):
        specden.Denoiser(model="no/such/model.safetensors")
    with pytest.raises(specden.Error, match="precision"):
        specden.denoise(**inputs, precision="fp8")
    bad = inputs["color"].copy()
    bad[3, 4, 1] = np.nan  # replaced and counted, not an error
    assert np.isfinite(specden.denoise(bad, mode="mc")).all()


def test_the_gil_is_released_while_denoising(inputs):
    big = {k: np.tile(v, (4, 4, 1) if v.ndim == 3 else (4, 4)) for k, v in inputs.items()}
    done = threading.Event()
    def work():
        specden.denoise(**big, precision="fp32")
        done.set()
    t = threading.Thread(target=work)
    ticks = 0
    t.start()
    while not done.is_set():  # Python code runs on this thread meanwhile
        ticks += 1
        time.sleep(0.001)
    t.join()
    assert ticks > 20


def test_progress_reports_every_tile_and_false_cancels(inputs):
    calls = []
    def record(network, done, total):
        calls.append((network, done, total))
        return True
    # One tile for 64 x 64, run once per rotation of R, G, B (symmetric): the default
    # all-in-one network alone, and in the merge SRd, then mc once.
    d = specden.Denoiser(precision="fp32", max_memory_mb=1024)
    d.run(**inputs, progress=record)
    assert calls == [("single", 1, 3), ("single", 2, 3), ("single", 3, 3)]
    calls.clear()
    merged = specden.Denoiser(mode="merged", precision="fp32", max_memory_mb=1024)
    merged.run(**inputs, progress=record)
    assert calls == [("srd", 1, 3), ("srd", 2, 3), ("srd", 3, 3), ("mc", 1, 1)]

    seen = []
    def stop(network, done, total):
        seen.append(network)
        return False
    with pytest.raises(specden.Cancelled, match="cancelled"):
        merged.run(**inputs, progress=stop)
    assert seen == ["srd"]  # stopped at the first tile: mc never ran
    assert issubclass(specden.Cancelled, specden.Error)

    def boom(network, done, total):
        raise KeyError("from the callback")
    with pytest.raises(KeyError, match="from the callback"):
        d.run(**inputs, progress=boom)
    np.testing.assert_array_equal(d.run(**inputs), specden.denoise(**inputs, precision="fp32"))


def test_a_sequence_blends_the_previous_output_along_the_motion():
    # Two frames of a pbrt camera path: the second, given the first's output as previous
    # (with zero motion: arrays carry no camera), differs from a still and stays >= 0.
    frames = [os.path.join(DATA, "pbrt_moving64_f%d.exr" % k) for k in (0, 1)]
    colour = [channels(f, ["R", "G", "B"]) for f in frames]
    d = specden.Denoiser(temporal="blend")
    first = d.run(colour[0])
    np.testing.assert_array_equal(first, d.run(colour[0]))  # a first frame is a still
    still = d.run(colour[1])
    motion = np.zeros(colour[1].shape[:2] + (2,), np.float32)
    second = d.run(colour[1], previous=first, motion=motion)
    assert second.shape == still.shape
    assert not np.array_equal(second, still)
    assert second.min() >= 0
    # The temporal step is a blend: the frame stays near its still.
    assert np.mean((second - still) ** 2) < 0.1 * np.mean(still ** 2)
    # The default reads the history with the temporal network where one is installed (else
    # blends it): either way the frame follows its previous output.
    default = specden.Denoiser().run(colour[1], previous=first, motion=motion)
    assert not np.array_equal(default, still)
    assert default.min() >= 0
    with pytest.raises(specden.Error, match="temporal 'sometimes'"):
        specden.Denoiser(temporal="sometimes")
    with pytest.raises(ValueError, match="previous needs motion"):
        d.run(colour[1], previous=first)
    with pytest.raises(ValueError, match="motion: expected 2 or 4 channels"):
        d.run(colour[1], previous=first, motion=np.zeros(colour[1].shape[:2] + (3,), np.float32))
    with pytest.raises(ValueError, match="previous: shape"):
        d.run(colour[1], previous=first[:32], motion=motion)


SPECTRAL = os.path.join(DATA, "pbrt_spectral48_spp0016.exr")
SPECTRAL_GBUFFER = os.path.join(DATA, "pbrt_spectral48_gbuffer.exr")


def test_spectral_bands_are_denoised_with_their_wavelengths_like_the_command():
    buf = oiio.ImageBuf(SPECTRAL)
    names = list(buf.spec().channelnames)
    bands = specden.spectral_channels(names)
    assert len(bands) == 16
    assert bands[0][1] == pytest.approx(374.688) and bands[-1][1] == pytest.approx(815.312)
    assert specden.spectral_channels(["R", "G", "B"]) == []
    with pytest.raises(specden.Error, match="S0.4x0nm"):
        specden.spectral_channels(["R", "S0.4x0nm"])
    px = buf.get_pixels(oiio.FLOAT)
    g = oiio.ImageBuf(SPECTRAL_GBUFFER).get_pixels(oiio.FLOAT)
    gnames = list(oiio.ImageBuf(SPECTRAL_GBUFFER).spec().channelnames)
    aux = dict(albedo=g[..., [gnames.index("Albedo." + c) for c in "RGB"]],
               normal=g[..., [gnames.index("Ns." + c) for c in "XYZ"]], depth=g[..., gnames.index("P.Z")])
    idx = [c for c, _ in bands]
    rgb, out = specden.denoise(px[..., :3], **aux, bands=px[..., idx], wavelengths=[w for _, w in bands])
    assert rgb.shape == (48, 48, 3) and out.shape == (48, 48, 16) and out.dtype == np.float32
    assert out.min() >= 0
    assert not np.array_equal(out, px[..., idx])
    # The command on the file gives the same bands (to its half-float output).
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "out.exr")
        env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
        subprocess.run([CLI, SPECTRAL, "--albedo", SPECTRAL_GBUFFER, "--normal", SPECTRAL_GBUFFER, "--depth",
                        SPECTRAL_GBUFFER, "--denoise", "-o:datatype=float", path], check=True, capture_output=True, env=env)
        written = oiio.ImageBuf(path).get_pixels(oiio.FLOAT)[..., idx]
    np.testing.assert_allclose(out, written, rtol=1e-4, atol=1e-6)
    off = specden.denoise(px[..., :3], bands=px[..., idx], wavelengths=[w for _, w in bands], spectral="off")[1]
    np.testing.assert_array_equal(off, px[..., idx])
    with pytest.raises(ValueError, match="wavelengths"):
        specden.denoise(px[..., :3], bands=px[..., idx])
    with pytest.raises(ValueError, match="16 bands and 15 wavelengths"):
        specden.denoise(px[..., :3], bands=px[..., idx], wavelengths=[w for _, w in bands][:15])
    with pytest.raises(specden.Error, match="spectral 'wide'"):
        specden.denoise(px[..., :3], bands=px[..., idx], wavelengths=[w for _, w in bands], spectral="wide")


def test_spectral_rgb_weights_take_a_flat_spectrum_to_illuminant_e_in_rec709():
    w = specden.spectral_rgb_weights([360 + 470 / 16 * (i + 0.5) for i in range(16)])
    assert w.shape == (3, 16)
    # E (equal energy) in linear Rec.709, times the observer's y-bar integral over pbrt's scale.
    np.testing.assert_allclose(w.sum(axis=1), [1.2049, 0.9484, 0.9086], rtol=3e-3)
    with pytest.raises(specden.Error, match="increasing"):
        specden.spectral_rgb_weights([500, 400])


def test_version_and_build_info_are_the_commands():
    assert specden.__version__ == os.environ["SPECDEN_VERSION"]
    b = specden.build_info()
    assert b["version"] == specden.__version__
    assert b["commit"] == "unknown" or len(b["commit"].split("-")[0]) == 12
    assert b["onednn"] and b["isa"] and b["openimageio"] and b["opencolorio"]
    assert b["models"], "no shipped model found"
    for m in b["models"]:
        with open(os.path.join(m["folder"], m["file"]), "rb") as f:
            assert m["sha256"] == hashlib.sha256(f.read()).hexdigest(), m["file"]
        assert m["stage"] != "unknown" and m["error"] == "", m
    # The same text as the command's, which reads the same folders.
    # The command has its own sanitizer runtime in the sanitizer build: no preload.
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    out = subprocess.run([CLI, "--version"], check=True, capture_output=True, text=True, env=env).stdout
    assert out == b["text"]


def test_gamut_keeps_line_light_and_matches_the_command():
    # A crop of the held-out caustic scene 7019 (a 635-nm line: G negative almost everywhere).
    path = os.path.join(DATA, "caustic7019_crop64_spp0016.exr")
    px = {
        "color": channels(path, ["R", "G", "B"]),
        "albedo": channels(path, ["Albedo.R", "Albedo.G", "Albedo.B"]),
        "normal": channels(path, ["Ns.X", "Ns.Y", "Ns.Z"]),
        "depth": channels(path, ["P.Z"])[..., 0],
    }
    luma = lambda x: (x[..., :3] @ np.array([0.2126, 0.7152, 0.0722])).mean()
    on = specden.denoise(**px, precision="fp32")
    off = specden.denoise(**px, precision="fp32", gamut=False, emitters=False)
    assert abs(luma(on) / luma(px["color"]) - 1) < 0.05
    assert luma(off) / luma(px["color"]) > 1.2
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.exr")
        env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
        subprocess.run([CLI, path, "--denoise:precision=fp32:gamut=0:emitters=0", "-o:datatype=float", out],
                       check=True, capture_output=True, env=env)
        np.testing.assert_array_equal(off, channels(out, ["R", "G", "B"]))
