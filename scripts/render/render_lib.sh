# shellcheck shell=bash disable=SC2154  # $pbrt and $threads come from the caller
# Sourced by render_scenes.sh and render_realisations.sh: one pbrt render into specden's
# channels. Expects $pbrt and $threads to be set by the caller.
#   render SCENE.pbrt OUT.exr SPP SEED
# Keeps the channels specden reads (those of ../shared/dataset), in half float with ZIP,
# written to temporary names and renamed when complete; an existing OUT.exr is skipped, so
# an interrupted run resumes.
keep="R,G,B,Albedo.R,Albedo.G,Albedo.B,Ns.X,Ns.Y,Ns.Z,P.Z,Variance.R,Variance.G,Variance.B"

render() {
  [ -s "$2" ] && return 0
  local full="$2.full.tmp.exr" part="$2.part.tmp.exr"
  "$pbrt" --quiet --nthreads "$threads" --spp "$3" --seed "$4" --outfile "$full" "$1"
  oiiotool --nosoftwareattrib "$full" --ch "$keep" --eraseattrib Exif:ImageHistory -d half \
    --compression zip -o "$part"
  mv "$part" "$2"
  rm -f "$full"
}
