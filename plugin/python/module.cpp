// SPDX-License-Identifier: Apache-2.0
// The Python module `specden` (pybind11): numpy arrays in, a new float32 array out.
// Arrays are wrapped as OIIO images with their own strides and pixel type, so the
// caller never copies and the library reads them where they are; the GIL is
// released while the networks run.
#include "specden/build_info.h"
#include "specden/denoise.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

namespace py = pybind11;

namespace {

struct Cancelled {};  // the progress callback returned False (or raised)

std::string shape_of(const py::array& a)
{
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i)
        s += (i ? ", " : "") + std::to_string(a.shape(i));
    return s + (a.ndim() == 1 ? ",)" : ")");
}

OIIO::TypeDesc pixel_type(const py::array& a, const char* name)
{
    const py::dtype dt = a.dtype();
    if (dt.is(py::dtype::of<float>())) return OIIO::TypeDesc::FLOAT;
    if (dt.is(py::dtype::of<double>())) return OIIO::TypeDesc::DOUBLE;
    if (dt.kind() == 'f' && dt.itemsize() == 2) return OIIO::TypeDesc::HALF;
    throw py::value_error(std::string(name) + ": dtype " + py::str(py::handle(dt)).cast<std::string>() +
                          " is not float16, float32 or float64");
}

/// An image over an array's memory, with the array's own row and pixel strides and
/// pixel type, so that nothing is copied. Only an array whose channels are not
/// adjacent (channel-planar, e.g. Fortran order) is copied once, into `keep`.
struct Wrapped {
    py::array keep;
    OIIO::ImageBuf image;
};

/// `channels`: the counts the argument may have (3 or 4 for colour, 1 for depth).
/// `height` < 0: any size (the colour image itself).
Wrapped wrap(py::array a, const char* name, std::initializer_list<int> channels, int height, int width)
{
    const bool planar = a.ndim() == 2;  // depth may come as H x W
    if (!(a.ndim() == 3 || (planar && *channels.begin() == 1)))
        throw py::value_error(std::string(name) + ": expected an H x W x C array, got shape " + shape_of(a));
    const int nc = planar ? 1 : int(a.shape(2));
    bool allowed = false;
    for (int c : channels) allowed |= nc == c;
    if (!allowed) {
        std::string list;
        for (int c : channels) list += (list.empty() ? "" : " or ") + std::to_string(c);
        throw py::value_error(std::string(name) + ": expected " + list + " channels, got shape " + shape_of(a));
    }
    if (height >= 0 && (a.shape(0) != height || a.shape(1) != width))
        throw py::value_error(std::string(name) + ": shape " + shape_of(a) + " does not match the colour image's " +
                              std::to_string(height) + " x " + std::to_string(width));
    if (a.shape(0) < 1 || a.shape(1) < 1)
        throw py::value_error(std::string(name) + ": empty image, shape " + shape_of(a));
    const OIIO::TypeDesc type = pixel_type(a, name);
    if (!planar && a.strides(2) != py::ssize_t(type.size()))
        a = py::module_::import("numpy").attr("ascontiguousarray")(a);
    OIIO::ImageSpec spec(int(a.shape(1)), int(a.shape(0)), nc, type);
    spec.channelnames = nc == 1 ? std::vector<std::string>{"Z"}
                        : nc == 3 ? std::vector<std::string>{"R", "G", "B"}
                                  : std::vector<std::string>{"R", "G", "B", "A"};
    if (nc == 4) spec.alpha_channel = 3;
    // OIIO reads the pixels in place; it never writes to an input.
    OIIO::ImageBuf image(spec, const_cast<void*>(a.data()), a.strides(1), a.strides(0));
    return {std::move(a), std::move(image)};
}

specden::Options options_from(const std::string& mode, const std::string& precision, float exposure,
                              int max_memory_mb, const std::optional<std::string>& model,
                              const std::optional<std::string>& mc_model, const std::optional<bool>& symmetric,
                              const std::optional<bool>& anchor, const std::string& spectral = "shared",
                              bool band_match = true, bool gamut = true, bool emitters = true,
                              const std::string& temporal = "network",
                              const std::optional<std::string>& temporal_model = std::nullopt)
{
    specden::Options o;
    o.temporal_method = temporal;
    if (temporal_model) o.temporal_model = *temporal_model;
    o.gamut = gamut;
    o.emitters = emitters;
    o.spectral = spectral;
    o.spectral_match = band_match;
    o.mode = mode;
    o.precision = precision;
    o.exposure = exposure;
    o.max_memory_mb = max_memory_mb;
    // model= names the mode's own network: the all-in-one, the preview or SRd's.
    if (model) (mode == "single" ? o.single_model : mode == "fast" ? o.fast_model : o.model) = *model;
    if (mc_model) o.mc_model = *mc_model;
    if (symmetric) o.symmetric = *symmetric ? 1 : 0;
    if (anchor) o.anchor = *anchor ? 1 : 0;
    return o;
}

class PyDenoiser {
public:
    explicit PyDenoiser(const specden::Options& o) : m_denoiser(o)
    {
        if (!m_denoiser.ok()) throw specden_error(m_denoiser.error());
    }

    py::object run(const py::array& color, const std::optional<py::array>& albedo,
                   const std::optional<py::array>& normal, const std::optional<py::array>& depth,
                   const std::optional<py::array>& variance, int spp, const py::object& progress,
                   const std::optional<py::array>& previous = std::nullopt,
                   const std::optional<py::array>& motion = std::nullopt,
                   const std::optional<py::array>& bands = std::nullopt,
                   const std::optional<std::vector<double>>& wavelengths = std::nullopt)
    {
        const Wrapped wrapped_color = wrap(color, "color", {3, 4}, -1, -1);
        const int h = int(color.shape(0)), w = int(color.shape(1)), nc = wrapped_color.image.spec().nchannels;
        // A spectral image: the colour and the bands in one image of the spectral layout
        // (S0.<wavelength>nm channels after R, G, B), the library's own input.
        OIIO::ImageBuf spectral_image;
        int nbands = 0;
        if (bands.has_value() != wavelengths.has_value())
            throw py::value_error(bands ? "bands needs wavelengths: one per band, in nm"
                                        : "wavelengths are for bands: give bands (H x W x N) too");
        if (bands) {
            if (bands->ndim() != 3 || bands->shape(0) != h || bands->shape(1) != w)
                throw py::value_error("bands: expected H x W x N matching the colour image's " + std::to_string(h) +
                                      " x " + std::to_string(w) + ", got shape " + shape_of(*bands));
            nbands = int(bands->shape(2));
            if (nbands < 1 || size_t(nbands) != wavelengths->size())
                throw py::value_error("bands: " + std::to_string(nbands) + " bands and " +
                                      std::to_string(wavelengths->size()) + " wavelengths");
            pixel_type(*bands, "bands");
            std::vector<std::string> names{"R", "G", "B"};
            if (nc == 4) names.emplace_back("A");
            for (double nm : *wavelengths) {
                if (!(nm > 0) || !std::isfinite(nm))
                    throw py::value_error("wavelengths: " + std::to_string(nm) + " is not a wavelength in nm");
                std::string q = OIIO::Strutil::fmt::format("{:.6g}", nm);
                std::replace(q.begin(), q.end(), '.', ',');  // a '.' would start a layer
                names.push_back("S0." + q + "nm");
            }
            OIIO::ImageSpec spec(w, h, nc + nbands, OIIO::TypeDesc::FLOAT);
            spec.channelnames = names;
            if (nc == 4) spec.alpha_channel = 3;
            spec.attribute("spectralLayoutVersion", "1.0");
            spectral_image.reset(spec);
            const py::array b = py::module_::import("numpy").attr("ascontiguousarray")(*bands, "float32");
            wrapped_color.image.get_pixels(OIIO::ROI(0, w, 0, h, 0, 1, 0, nc), OIIO::TypeDesc::FLOAT,
                                           spectral_image.localpixels(), sizeof(float) * (nc + nbands),
                                           sizeof(float) * (nc + nbands) * w);
            spectral_image.set_pixels(OIIO::ROI(0, w, 0, h, 0, 1, nc, nc + nbands), OIIO::TypeDesc::FLOAT, b.data());
        }
        const OIIO::ImageBuf& src = bands ? spectral_image : wrapped_color.image;
        specden::Aux aux;
        std::vector<py::array> keep;  // copies of channel-planar inputs, alive for the run
        auto take = [&](const std::optional<py::array>& a, const char* name, std::initializer_list<int> channels,
                        OIIO::ImageBuf& into, std::string& names, const char* channel_names) {
            if (!a) return;
            Wrapped wrapped = wrap(*a, name, channels, h, w);
            keep.push_back(std::move(wrapped.keep));
            into = std::move(wrapped.image);
            names = into.spec().nchannels == 1 ? "Z" : channel_names;
        };
        take(albedo, "albedo", {3, 4}, aux.albedo, aux.albedo_channels, "R,G,B");
        take(normal, "normal", {3}, aux.normal, aux.normal_channels, "R,G,B");
        take(depth, "depth", {1}, aux.depth, aux.depth_channels, "Z");
        // Per-sample variance (pbrt-v4's Variance.*): a model with the variance
        // feature is picked where it is given; spp turns it into the pixel's noise.
        take(variance, "variance", {3}, aux.variance, aux.variance_channels, "R,G,B");
        if (variance && spp <= 0)
            throw py::value_error("variance needs spp, the samples per pixel of the render");
        aux.samples_per_pixel = spp;
        // A frame of a sequence: the previous frame's output and the motion to it.
        if (previous && !motion)
            throw py::value_error("previous needs motion: H x W x 2 (pixels towards where each point was in the "
                                  "previous frame, y down; zeros for a camera that does not move) or H x W x 4 "
                                  "(Blender's Vector pass)");
        if (motion && !previous) throw py::value_error("motion is for a frame with its previous output: give previous");
        if (previous) {
            Wrapped p = wrap(*previous, "previous", {3, 4}, h, w);
            keep.push_back(std::move(p.keep));
            aux.previous = std::move(p.image);
            Wrapped m = wrap(*motion, "motion", {2, 4}, h, w);
            keep.push_back(std::move(m.keep));
            aux.motion = std::move(m.image);
            const bool vector = aux.motion.spec().nchannels == 4;
            aux.motion.specmod().channelnames = vector ? std::vector<std::string>{"Vector.X", "Vector.Y", "Vector.Z", "Vector.W"}
                                                       : std::vector<std::string>{"X", "Y"};
            aux.motion_channels = vector ? "Vector.X,Vector.Y,Vector.Z,Vector.W" : "X,Y";
        }
        std::string missing;
        for (const std::string& input : m_denoiser.required_inputs()) {
            const bool given = (input == "albedo" && albedo) || (input == "normal" && normal) ||
                               (input == "depth" && depth);
            if (!given) missing += (missing.empty() ? "" : ", ") + input;
        }
        if (!missing.empty())
            throw py::value_error("the networks of this mode also need " + missing +
                                  "; pass them, or run on colour alone with the default mode and its shipped "
                                  "models, or with mode=\"mc\"");

        // Progress is called with the GIL held; False (or an exception) cancels.
        std::optional<py::error_already_set> raised;
        specden::Progress report;
        if (!progress.is_none())
            report = [&](const char* network, int done, int total) {
                py::gil_scoped_acquire gil;
                try {
                    const py::object r = progress(network, done, total);
                    return r.is_none() || r.cast<bool>();
                } catch (py::error_already_set& e) {
                    raised = std::move(e);
                    return false;
                }
            };
        OIIO::ImageBuf dst;
        bool ok;
        {
            py::gil_scoped_release nogil;
            ok = m_denoiser.run(dst, src, aux, {}, 0, nullptr, report);
        }
        if (raised) throw std::move(*raised);
        if (!ok) {
            const std::string error = dst.geterror();
            if (error == "cancelled") throw Cancelled{};
            throw specden_error(error);
        }
        py::array_t<float> out({py::ssize_t(h), py::ssize_t(w), py::ssize_t(nc)});
        py::buffer_info info = out.request();
        {
            py::gil_scoped_release nogil;
            // RGB from the result; alpha, if any, straight from the input.
            dst.get_pixels(OIIO::ROI(0, w, 0, h, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, info.ptr,
                           sizeof(float) * nc, sizeof(float) * nc * w);
            if (nc == 4)
                src.get_pixels(OIIO::ROI(0, w, 0, h, 0, 1, 3, 4), OIIO::TypeDesc::FLOAT,
                               static_cast<float*>(info.ptr) + 3, sizeof(float) * nc, sizeof(float) * nc * w);
        }
        if (!bands) return std::move(out);
        py::array_t<float> denoised_bands({py::ssize_t(h), py::ssize_t(w), py::ssize_t(nbands)});
        dst.get_pixels(OIIO::ROI(0, w, 0, h, 0, 1, nc, nc + nbands), OIIO::TypeDesc::FLOAT,
                       denoised_bands.request().ptr);
        return py::make_tuple(out, denoised_bands);
    }

    std::vector<std::string> inputs() const { return m_denoiser.inputs(); }
    std::vector<std::string> required_inputs() const { return m_denoiser.required_inputs(); }

    static py::object error_type;

private:
    static py::error_already_set specden_error(const std::string& message)
    {
        PyErr_SetString(error_type.ptr(), message.c_str());
        return py::error_already_set();
    }
    specden::Denoiser m_denoiser;
};

py::object PyDenoiser::error_type;

}  // namespace

PYBIND11_MODULE(specden, m)
{
    m.doc() = "specden: removes the colour noise of spectral Monte Carlo renders";
    m.attr("__version__") = specden::version();
    static py::exception<std::runtime_error> error(m, "Error", PyExc_RuntimeError);
    PyDenoiser::error_type = error;
    static py::exception<Cancelled> cancelled(m, "Cancelled", error.ptr());
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const Cancelled&) {
            PyErr_SetString(cancelled.ptr(), "cancelled");
        }
    });
    m.attr("Error").attr("__doc__") = "An error from specden; the message names the file, channel or value.";
    m.attr("Cancelled").attr("__doc__") = "The progress callback returned False: the run was stopped.";

    py::class_<PyDenoiser>(m, "Denoiser",
                           "Loads the models once; run() denoises one frame. For hosts that run per frame.")
        .def(py::init([](const std::string& mode, const std::string& precision, float exposure,
                         int max_memory_mb, const std::optional<std::string>& model,
                         const std::optional<std::string>& mc_model, const std::optional<bool>& symmetric,
                         const std::optional<bool>& anchor, const std::string& spectral, bool band_match,
                         bool gamut, bool emitters, const std::string& temporal,
                         const std::optional<std::string>& temporal_model) {
                 return std::make_unique<PyDenoiser>(options_from(mode, precision, exposure, max_memory_mb, model,
                                                                  mc_model, symmetric, anchor, spectral, band_match,
                                                                  gamut, emitters, temporal, temporal_model));
             }),
             py::kw_only(), py::arg("mode") = "single", py::arg("precision") = "auto", py::arg("exposure") = 0.f,
             py::arg("max_memory_mb") = 1024, py::arg("model") = py::none(), py::arg("mc_model") = py::none(),
             py::arg("symmetric") = py::none(), py::arg("anchor") = py::none(), py::arg("spectral") = "shared",
             py::arg("band_match") = true, py::arg("gamut") = true, py::arg("emitters") = true,
             py::arg("temporal") = "network", py::arg("temporal_model") = py::none())
        .def("run", &PyDenoiser::run, py::arg("color"), py::arg("albedo") = py::none(),
             py::arg("normal") = py::none(), py::arg("depth") = py::none(), py::kw_only(),
             py::arg("variance") = py::none(), py::arg("spp") = 0, py::arg("progress") = py::none(),
             py::arg("previous") = py::none(), py::arg("motion") = py::none(), py::arg("bands") = py::none(),
             py::arg("wavelengths") = py::none(),
             "Denoises H x W x 3 (or x 4, alpha passed through) colour; returns a new float32 array.\n"
             "A spectral image: bands (H x W x N emissive bands) and wavelengths (N, in nm) are denoised too,\n"
             "and (colour, bands) is returned, the bands held to the colour through the CIE 1931 observer.\n"
             "A frame of a sequence: previous (the array run() returned for the frame before) and motion\n"
             "(H x W x 2: pixels to where each point was in the previous frame, y down; or H x W x 4, Blender's\n"
             "Vector pass): the previous output, warped, is read by the temporal network (temporal='network',\n"
             "where one is installed or given as temporal_model) or blended into this frame (temporal='blend'):\n"
             "no shimmer from frame to frame.")
        .def_property_readonly("inputs", &PyDenoiser::inputs,
                               "Auxiliary inputs some loaded model reads: 'albedo', 'normal', 'depth'. A frame "
                               "without some runs the model trained for what it has.")
        .def_property_readonly("required_inputs", &PyDenoiser::required_inputs,
                               "Those of inputs that a frame cannot do without (none in the default mode).");

    m.def(
        "spectral_channels",
        [](const std::vector<std::string>& names) {
            OIIO::ImageSpec spec(1, 1, int(names.size()), OIIO::TypeDesc::FLOAT);
            spec.channelnames = names;
            std::vector<std::pair<int, double>> out;
            try {
                for (const specden::SpectralChannel& c : specden::spectral_channels(spec))
                    out.emplace_back(c.channel, c.wavelength_nm);
            } catch (const std::exception& e) {
                PyErr_SetString(PyDenoiser::error_type.ptr(), e.what());
                throw py::error_already_set();
            }
            return out;
        },
        py::arg("channel_names"),
        "The emissive bands (S0.*) among an image's channel names, e.g. OpenImageIO's spec.channelnames:\n"
        "a list of (channel index, wavelength in nm) by increasing wavelength; empty for an RGB image.\n"
        "A malformed band name or a repeated wavelength raises specden.Error.");

    m.def(
        "spectral_rgb_weights",
        [](const std::vector<double>& wavelengths) {
            std::vector<double> w;
            try {
                w = specden::spectral_rgb_weights(wavelengths);
            } catch (const std::exception& e) {
                PyErr_SetString(PyDenoiser::error_type.ptr(), e.what());
                throw py::error_already_set();
            }
            const py::ssize_t n = py::ssize_t(wavelengths.size());
            py::array_t<double> out({py::ssize_t(3), n});
            std::copy(w.begin(), w.end(), out.mutable_data());
            return out;
        },
        py::arg("wavelengths"),
        "3 x N weights taking bands at these wavelengths (nm, increasing) to linear Rec.709 RGB: the CIE 1931\n"
        "observer over each band's bucket, at pbrt-v4's scale. rgb = bands @ weights.T views a band image.");

    m.def(
        "build_info",
        [] {
            using namespace pybind11::literals;
            const specden::BuildInfo b = specden::build_info();
            py::list models;
            for (const specden::ModelInfo& mi : b.models)
                models.append(py::dict("file"_a = mi.file, "folder"_a = mi.folder, "sha256"_a = mi.sha256,
                                       "stage"_a = mi.stage, "train_steps"_a = mi.train_steps, "error"_a = mi.error));
            return py::dict("version"_a = b.version, "commit"_a = b.commit, "compiler"_a = b.compiler,
                            "build_type"_a = b.build_type, "onednn"_a = b.onednn, "isa"_a = b.isa,
                            "openimageio"_a = b.openimageio, "opencolorio"_a = b.opencolorio,
                            "model_folders"_a = b.model_folders, "models"_a = models, "text"_a = b.text("specden"));
        },
        "The build and the shipped models, as `specden --version` prints them ('text'): version, commit\n"
        "('unknown' outside a git checkout), compiler, build_type, onednn and the isa it runs, openimageio,\n"
        "opencolorio, model_folders looked in, and models: a dict per file (file, folder, sha256, the recipe\n"
        "stage that made it, train_steps, error where it could not be read).");

    m.def(
        "denoise",
        [](const py::array& color, const std::optional<py::array>& albedo, const std::optional<py::array>& normal,
           const std::optional<py::array>& depth, const std::optional<py::array>& variance, int spp,
           const std::string& mode, const std::string& precision, float exposure, int max_memory_mb,
           const std::optional<std::string>& model, const std::optional<std::string>& mc_model,
           const std::optional<bool>& symmetric, const std::optional<bool>& anchor, const py::object& progress,
           const std::optional<py::array>& previous, const std::optional<py::array>& motion,
           const std::optional<py::array>& bands, const std::optional<std::vector<double>>& wavelengths,
           const std::string& spectral, bool band_match, bool gamut, bool emitters, const std::string& temporal,
           const std::optional<std::string>& temporal_model) {
            PyDenoiser d(options_from(mode, precision, exposure, max_memory_mb, model, mc_model, symmetric, anchor,
                                      spectral, band_match, gamut, emitters, temporal, temporal_model));
            return d.run(color, albedo, normal, depth, variance, spp, progress, previous, motion, bands, wavelengths);
        },
        py::arg("color"), py::arg("albedo") = py::none(), py::arg("normal") = py::none(),
        py::arg("depth") = py::none(), py::kw_only(), py::arg("variance") = py::none(), py::arg("spp") = 0,
        py::arg("mode") = "single", py::arg("precision") = "auto",
        py::arg("exposure") = 0.f, py::arg("max_memory_mb") = 1024, py::arg("model") = py::none(),
        py::arg("mc_model") = py::none(), py::arg("symmetric") = py::none(), py::arg("anchor") = py::none(),
        py::arg("progress") = py::none(), py::arg("previous") = py::none(), py::arg("motion") = py::none(),
        py::arg("bands") = py::none(), py::arg("wavelengths") = py::none(), py::arg("spectral") = "shared",
        py::arg("band_match") = true, py::arg("gamut") = true, py::arg("emitters") = true,
        py::arg("temporal") = "network", py::arg("temporal_model") = py::none(),
        "Denoises colour (H x W x 3 or x 4; float16, float32 or float64; any strides) with optional albedo,\n"
        "normal (H x W x 3) and depth (H x W or H x W x 1); variance (H x W x 3, per sample, with spp) picks\n"
        "the model with the variance feature where one is installed. Returns a float32 array of colour's shape.\n"
        "symmetric and anchor (None: the mode's default) are the command's :symmetric= and :anchor=;\n"
        "gamut and emitters its :gamut= and :emitters= (narrow-band light, lamps seen directly).\n"
        "progress(network, done, total) is called after each tile; returning False cancels (specden.Cancelled).\n"
        "previous and motion: a frame of a sequence (see Denoiser.run); temporal: 'network' or 'blend',\n"
        "temporal_model: the temporal network's weights (the command's :temporal= and :temporalmodel=).\n"
        "bands (H x W x N) and wavelengths (N, nm): a spectral image's emissive bands, denoised too; then\n"
        "(colour, bands) is returned. spectral: 'shared' (default), 'per-band' or 'off'; band_match: hold the\n"
        "bands to the denoised colour through the CIE 1931 observer.");
}
