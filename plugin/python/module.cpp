// SPDX-License-Identifier: Apache-2.0
// The Python module `specden` (pybind11): numpy arrays in, a new float32 array out.
// Arrays are wrapped as OIIO images with their own strides and pixel type, so the
// caller never copies and the library reads them where they are; the GIL is
// released while the networks run.
#include "specden/denoise.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <OpenImageIO/imagebufalgo.h>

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
                              const std::optional<bool>& anchor)
{
    specden::Options o;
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

    py::array_t<float> run(const py::array& color, const std::optional<py::array>& albedo,
                           const std::optional<py::array>& normal, const std::optional<py::array>& depth,
                           const std::optional<py::array>& variance, int spp, const py::object& progress,
                           const std::optional<py::array>& previous = std::nullopt,
                           const std::optional<py::array>& motion = std::nullopt)
    {
        const Wrapped wrapped_color = wrap(color, "color", {3, 4}, -1, -1);
        const OIIO::ImageBuf& src = wrapped_color.image;
        const int h = int(color.shape(0)), w = int(color.shape(1)), nc = src.spec().nchannels;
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
        return out;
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
    m.attr("__version__") = SPECDEN_VERSION;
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
                         const std::optional<bool>& anchor) {
                 return std::make_unique<PyDenoiser>(
                     options_from(mode, precision, exposure, max_memory_mb, model, mc_model, symmetric, anchor));
             }),
             py::kw_only(), py::arg("mode") = "single", py::arg("precision") = "auto", py::arg("exposure") = 0.f,
             py::arg("max_memory_mb") = 1024, py::arg("model") = py::none(), py::arg("mc_model") = py::none(),
             py::arg("symmetric") = py::none(), py::arg("anchor") = py::none())
        .def("run", &PyDenoiser::run, py::arg("color"), py::arg("albedo") = py::none(),
             py::arg("normal") = py::none(), py::arg("depth") = py::none(), py::kw_only(),
             py::arg("variance") = py::none(), py::arg("spp") = 0, py::arg("progress") = py::none(),
             py::arg("previous") = py::none(), py::arg("motion") = py::none(),
             "Denoises H x W x 3 (or x 4, alpha passed through) colour; returns a new float32 array.\n"
             "A frame of a sequence: previous (the array run() returned for the frame before) and motion\n"
             "(H x W x 2: pixels to where each point was in the previous frame, y down; or H x W x 4, Blender's\n"
             "Vector pass) blend the previous output, warped, into this frame: no shimmer from frame to frame.")
        .def_property_readonly("inputs", &PyDenoiser::inputs,
                               "Auxiliary inputs some loaded model reads: 'albedo', 'normal', 'depth'. A frame "
                               "without some runs the model trained for what it has.")
        .def_property_readonly("required_inputs", &PyDenoiser::required_inputs,
                               "Those of inputs that a frame cannot do without (none in the default mode).");

    m.def(
        "denoise",
        [](const py::array& color, const std::optional<py::array>& albedo, const std::optional<py::array>& normal,
           const std::optional<py::array>& depth, const std::optional<py::array>& variance, int spp,
           const std::string& mode, const std::string& precision, float exposure, int max_memory_mb,
           const std::optional<std::string>& model, const std::optional<std::string>& mc_model,
           const std::optional<bool>& symmetric, const std::optional<bool>& anchor, const py::object& progress,
           const std::optional<py::array>& previous, const std::optional<py::array>& motion) {
            PyDenoiser d(options_from(mode, precision, exposure, max_memory_mb, model, mc_model, symmetric, anchor));
            return d.run(color, albedo, normal, depth, variance, spp, progress, previous, motion);
        },
        py::arg("color"), py::arg("albedo") = py::none(), py::arg("normal") = py::none(),
        py::arg("depth") = py::none(), py::kw_only(), py::arg("variance") = py::none(), py::arg("spp") = 0,
        py::arg("mode") = "single", py::arg("precision") = "auto",
        py::arg("exposure") = 0.f, py::arg("max_memory_mb") = 1024, py::arg("model") = py::none(),
        py::arg("mc_model") = py::none(), py::arg("symmetric") = py::none(), py::arg("anchor") = py::none(),
        py::arg("progress") = py::none(), py::arg("previous") = py::none(), py::arg("motion") = py::none(),
        "Denoises colour (H x W x 3 or x 4; float16, float32 or float64; any strides) with optional albedo,\n"
        "normal (H x W x 3) and depth (H x W or H x W x 1); variance (H x W x 3, per sample, with spp) picks\n"
        "the model with the variance feature where one is installed. Returns a float32 array of colour's shape.\n"
        "symmetric and anchor (None: the mode's default) are the command's :symmetric= and :anchor=.\n"
        "progress(network, done, total) is called after each tile; returning False cancels (specden.Cancelled).\n"
        "previous and motion: a frame of a sequence (see Denoiser.run).");
}
