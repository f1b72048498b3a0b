# SPDX-License-Identifier: Apache-2.0
"""specden for Blender 3.4 (Debian's, which has no denoiser of its own).

Image Editor > Image > Spectral Denoise denoises the Render Result (or the active
image) with the view layer's Denoising Albedo, Normal and Depth passes where it has
them (the default network has weights for colour alone and for colour + albedo too),
into a new image. "Denoise after render" (Render Properties > specden) does it for every
rendered frame. The work is done by the `specden` Python module."""

bl_info = {
    "name": "specden",
    "author": "specden developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Image Editor > Image > Spectral Denoise; Render Properties > specden",
    "description": "Removes the colour noise of spectral and Cycles renders",
    "category": "Render",
}

import os
import sys
import tempfile
import threading

import bpy

from . import passes
from .passes import PASSES_HINT


def _module(context):
    """The specden module: from the add-on's 'module folder' preference, else where
    Debian's python3 finds it (cmake --install puts it in dist-packages)."""
    folder = _prefs(context).module_folder if _prefs(context) else ""
    if folder and folder not in sys.path:
        sys.path.insert(0, bpy.path.abspath(folder))
    import specden
    return specden


def version_label(context):
    """The panel's line naming the specden module that does the work, for bug reports."""
    try:
        return f"specden {_module(context).__version__}"
    except ImportError:
        return "specden: the Python module is not found (preferences: Module folder)"


def _prefs(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def _denoiser_options(context):
    p = _prefs(context)
    opts = {"mode": p.mode if p else "single", "precision": p.precision if p else "auto"}
    if p and p.models_folder:
        folder = bpy.path.abspath(p.models_folder)
        own = {"single": "aio", "fast": "fast"}.get(opts["mode"], "srd")  # the mode's own network
        opts["model"] = os.path.join(folder, own + ".safetensors")
        opts["mc_model"] = os.path.join(folder, "mc.safetensors")
    return opts


class SpecdenPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    models_folder: bpy.props.StringProperty(
        name="Models folder", subtype="DIR_PATH",
        description="Folder with aio.safetensors, srd.safetensors, mc.safetensors and fast.safetensors (empty: the installed models)")
    module_folder: bpy.props.StringProperty(
        name="Module folder", subtype="DIR_PATH",
        description="Folder of the specden Python module, e.g. a build's python/ (empty: installed)")
    precision: bpy.props.EnumProperty(
        name="Precision", default="auto",
        items=[("auto", "Auto", "bf16 where the CPU has it, else fp32"),
               ("fp32", "fp32", "Always 32-bit floats"), ("bf16", "bf16", "bfloat16 (needs AVX512-BF16 or AMX)")])
    mode: bpy.props.EnumProperty(
        name="Mode", default="single",
        items=[("single", "All-in-one", "One network for colour and luminance: the best, keeps texture; runs on any "
                "passes, best with Denoising Data"),
               ("merged", "Merged", "SRd's colour with the secondary denoiser's luminance (needs the passes)"),
               ("srd", "SRd", "The colour network alone (needs the passes)"),
               ("mc", "Colour only", "The secondary denoiser alone: reads no passes"),
               ("fast", "Fast preview", "The preview network: a quarter of SRd's cost (needs the passes)")])

    def draw(self, context):
        col = self.layout.column()
        col.prop(self, "mode")
        col.prop(self, "precision")
        col.prop(self, "models_folder")
        col.prop(self, "module_folder")


_denoisers = {}  # one per setting: an animation loads the models once, not per frame
temporal_frames = []  # frames denoised with the frame before them, for hosts and tests


def _denoiser(context):
    specden = _module(context)
    options = _denoiser_options(context)
    key = tuple(sorted(options.items()))
    if key not in _denoisers:
        _denoisers.clear()  # the preferences changed: free the old networks
        _denoisers[key] = specden.Denoiser(**options)
    return _denoisers[key]


def _denoise_file(context, path, layer, camera, progress=None, previous=None):
    """Denoises one view layer of a multilayer EXR; returns (RGB float32 H x W x 3,
    top row first, the frame's passes from passes.read_layer, and the passes a
    richer model would have read: the default runs on whatever the layer has).
    previous: the denoised colour of the frame before, blended in along the layer's
    Vector pass (an animation: no shimmer from frame to frame); ignored without one."""
    d = _denoiser(context)
    frame = passes.read_layer(path, layer)
    temporal = {}
    if previous is not None and frame.get("motion") is not None and previous.shape == frame["color"].shape:
        temporal = {"previous": previous, "motion": frame["motion"]}
    frame["temporal"] = bool(temporal)
    missing = [name for name in d.required_inputs if frame.get(name) is None]
    if missing:
        raise passes.MissingPasses(missing, layer)
    normal = frame.get("normal")
    if normal is not None and camera is not None:
        normal = passes.camera_space_normals(normal, camera.matrix_world)
    rgb = d.run(frame["color"], frame.get("albedo") if "albedo" in d.inputs else None,
                normal if "normal" in d.inputs else None, frame.get("depth") if "depth" in d.inputs else None,
                progress=progress, **temporal)
    return rgb, frame, [name for name in d.inputs if frame.get(name) is None]


def _render_result_file(context, image):
    """The Render Result as a multilayer EXR with every pass (Blender keeps its
    pixels out of Python's reach, so it goes through a file)."""
    scene = context.scene
    settings = scene.render.image_settings
    saved = (settings.file_format, settings.color_depth)
    path = os.path.join(tempfile.mkdtemp(prefix="specden_"), "render_result.exr")
    try:
        settings.file_format = "OPEN_EXR_MULTILAYER"
        settings.color_depth = "32"
        image.save_render(path, scene=scene)
    finally:
        settings.file_format, settings.color_depth = saved
    return path


def _source(context):
    space = context.space_data if context.area and context.area.type == "IMAGE_EDITOR" else None
    image = space.image if space and space.image else bpy.data.images.get("Render Result")
    if image is None:
        raise RuntimeError("nothing to denoise: render first, or open an image in the Image Editor")
    if image.type == "RENDER_RESULT":
        return image, _render_result_file(context, image), context.view_layer.name
    path = bpy.path.abspath(image.filepath)
    if not path or not os.path.exists(path):
        raise RuntimeError(f"{image.name}: only the Render Result or an image saved as EXR can be denoised")
    return image, path, None


def _store(name, rgb, alpha):
    """A new float image named `name` (replacing one of that name) holding the result."""
    h, w = rgb.shape[:2]
    old = bpy.data.images.get(name)
    if old is not None:
        bpy.data.images.remove(old)
    image = bpy.data.images.new(name, w, h, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Linear"
    image.pixels.foreach_set(passes.to_blender_pixels(rgb, alpha))
    image.update()
    return image


class SPECDEN_OT_denoise(bpy.types.Operator):
    """Denoise the Render Result (or the active image) with specden"""
    bl_idname = "specden.denoise"
    bl_label = "Spectral Denoise"
    bl_options = {"REGISTER"}

    _thread = None
    _timer = None

    def _prepare(self, context):
        image, path, layer = _source(context)
        self._image_name = image.name
        self._path, self._layer = path, layer
        self._camera = context.scene.camera
        self._result = None
        self._error = None
        self._cancel = False
        self._done, self._total = 0, 1

    def _run(self, context):
        def progress(network, done, total):
            self._done, self._total = done, total
            return not self._cancel
        try:
            self._result = _denoise_file(context, self._path, self._layer, self._camera, progress)
        except Exception as e:  # reported on the main thread
            self._error = e

    def _finish(self, context):
        if self._error is not None:
            specden = sys.modules.get("specden")
            if specden is not None and isinstance(self._error, specden.Cancelled):
                self.report({"WARNING"}, "Spectral Denoise: cancelled")
                return {"CANCELLED"}
            self.report({"ERROR"}, f"Spectral Denoise: {self._error}")
            return {"CANCELLED"}
        rgb, frame, lacking = self._result
        out = _store(f"{self._image_name} (specden)", rgb, frame.get("alpha"))
        space = context.space_data if context.area and context.area.type == "IMAGE_EDITOR" else None
        if space is not None:
            space.image = out
        self.report({"INFO"}, f"Spectral Denoise: wrote image \"{out.name}\"")
        if lacking:
            self.report({"INFO"}, "Spectral Denoise: " + passes.improve_hint(lacking))
        return {"FINISHED"}

    def execute(self, context):
        # Scripts and background mode: synchronous.
        try:
            self._prepare(context)
        except Exception as e:
            self.report({"ERROR"}, f"Spectral Denoise: {e}")
            return {"CANCELLED"}
        self._run(context)
        return self._finish(context)

    def invoke(self, context, event):
        # The UI: denoise on a thread (the module releases the GIL), show progress,
        # and let Esc cancel through the progress callback.
        try:
            self._prepare(context)
        except Exception as e:
            self.report({"ERROR"}, f"Spectral Denoise: {e}")
            return {"CANCELLED"}
        self._thread = threading.Thread(target=self._run, args=(context,), daemon=True)
        self._thread.start()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._cancel = True
        if event.type != "TIMER":
            return {"RUNNING_MODAL"}
        wm = context.window_manager
        wm.progress_update(int(100 * self._done / max(1, self._total)))
        context.workspace.status_text_set(f"Spectral Denoise: tile {self._done}/{self._total} (Esc cancels)")
        if self._thread.is_alive():
            return {"RUNNING_MODAL"}
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)
        return self._finish(context)


def _render_started(scene, _depsgraph=None):
    scene.specden.frames_written = False
    # An animation is denoised as a sequence, which follows each pixel along the Vector
    # pass: turn it on (Cycles writes it only with motion blur off).
    _vector_pass_on(scene.specden, None)


def _previous_output(scene, frame):
    """The denoised colour of `frame` - 1 as written (this render's, or an earlier one's
    when a render restarts at `frame`), else None."""
    s = scene.specden
    path = bpy.path.abspath(scene.render.frame_path(frame=frame - 1))
    target = path if s.animation_output == "REPLACE" else passes.beside(path)
    if frame - 1 < scene.frame_start or not os.path.exists(target):
        return None
    try:
        return passes.read_layer(target, _view_layer_name(scene))["color"]
    except RuntimeError:
        return None


def _after_render_frame(scene, _depsgraph=None):
    """A frame was written (an animation, or a still with write_still): denoise that
    file, into it or beside it."""
    s = scene.specden
    s.frames_written = True
    if not s.denoise_after_render:
        return
    path = bpy.path.abspath(scene.render.frame_path(frame=scene.frame_current))
    if scene.render.image_settings.file_format != "OPEN_EXR_MULTILAYER":
        print(f"specden: {path}: set the output to OpenEXR MultiLayer, so that the passes are written",
              file=sys.stderr)
        return
    try:
        rgb, frame, lacking = _denoise_file(bpy.context, path, _view_layer_name(scene), scene.camera,
                                            previous=_previous_output(scene, scene.frame_current))
        target = path if s.animation_output == "REPLACE" else passes.beside(path)
        passes.write_result(path, target, frame, rgb)
        if frame["temporal"]:
            temporal_frames.append(scene.frame_current)
        print(f"specden: denoised {path} -> {target}" + (" (temporal, with the frame before)" if frame["temporal"] else "")
              + (f"; {passes.improve_hint(lacking)}" if lacking else ""))
    except Exception as e:
        print(f"specden: {path}: {e}", file=sys.stderr)


def _after_render(scene, _depsgraph=None):
    """A still that wrote no file: denoise the Render Result into a new image."""
    s = scene.specden
    if not s.denoise_after_render or s.frames_written:
        return
    image = bpy.data.images.get("Render Result")
    if image is None:
        return
    try:
        path = _render_result_file(bpy.context, image)
        rgb, frame, lacking = _denoise_file(bpy.context, path, _view_layer_name(scene), scene.camera)
        out = _store("Render Result (specden)", rgb, frame.get("alpha"))
        print(f"specden: denoised the Render Result into \"{out.name}\""
              + (f"; {passes.improve_hint(lacking)}" if lacking else ""))
    except Exception as e:
        print(f"specden: Denoise after render: {e}", file=sys.stderr)


def _view_layer_name(scene):
    view_layer = getattr(bpy.context, "view_layer", None)
    return view_layer.name if view_layer is not None else scene.view_layers[0].name


def _vector_pass_on(settings, context):
    """Turning the add-on's denoising on turns the Vector pass on (see _render_started)."""
    scene = settings.id_data
    if settings.denoise_after_render and not scene.render.use_motion_blur:
        for view_layer in scene.view_layers:
            view_layer.use_pass_vector = True


class SpecdenSceneSettings(bpy.types.PropertyGroup):
    denoise_after_render: bpy.props.BoolProperty(
        name="Denoise after render", default=False, update=_vector_pass_on,
        description="Denoise every rendered frame: a still into the image \"Render Result (specden)\", "
                    "an animation's frames into their output files or beside them, each with the frame "
                    "before along the Vector pass (turned on with this)")
    animation_output: bpy.props.EnumProperty(
        name="Animation frames", default="BESIDE",
        items=[("BESIDE", "Beside the output", "Write frame_0001_denoised.exr next to frame_0001.exr"),
               ("REPLACE", "Replace the output", "Overwrite each output file with its denoised frame")])
    frames_written: bpy.props.BoolProperty(options={"HIDDEN", "SKIP_SAVE"})


class SPECDEN_PT_render(bpy.types.Panel):
    bl_label = "specden"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"

    def draw(self, context):
        s = context.scene.specden
        self.layout.prop(s, "denoise_after_render")
        row = self.layout.row()
        row.enabled = s.denoise_after_render
        row.prop(s, "animation_output")
        vl = context.view_layer
        if not vl.cycles.denoising_store_passes:
            self.layout.label(text=f"Turn on {PASSES_HINT} for the best result", icon="INFO")
        self.layout.label(text=version_label(context))


def _menu(self, context):
    self.layout.operator(SPECDEN_OT_denoise.bl_idname, text="Spectral Denoise")


_classes = (SpecdenPreferences, SpecdenSceneSettings, SPECDEN_OT_denoise, SPECDEN_PT_render)
_handlers = (("render_init", _render_started), ("render_write", _after_render_frame),
             ("render_complete", _after_render))


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.specden = bpy.props.PointerProperty(type=SpecdenSceneSettings)
    bpy.types.IMAGE_MT_image.append(_menu)
    for name, fn in _handlers:
        getattr(bpy.app.handlers, name).append(fn)


def unregister():
    _denoisers.clear()
    for name, fn in _handlers:
        handlers = getattr(bpy.app.handlers, name)
        if fn in handlers:
            handlers.remove(fn)
    bpy.types.IMAGE_MT_image.remove(_menu)
    del bpy.types.Scene.specden
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
