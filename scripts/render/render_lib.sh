# shellcheck shell=bash disable=SC2154  # $pbrt and $threads come from the caller
# Sourced by render_scenes.sh and render_realisations.sh: one pbrt render into specden's
# channels. Expects $pbrt and $threads to be set by the caller.
#   render SCENE.pbrt OUT.exr SPP SEED
# Keeps the channels specden reads (those of ../shared/dataset), in half float with ZIP,
# written to temporary names and renamed when complete; an existing OUT.exr is skipped, so
# an interrupted run resumes.
keep="R,G,B,Albedo.R,Albedo.G,Albedo.B,Ns.X,Ns.Y,Ns.Z,P.Z,Variance.R,Variance.G,Variance.B"

# A scene with pbrt's spectral film keeps every channel it writes (R, G, B and the S0 bands of
# the OpenEXR spectral layout); its gbuffer*.exr files are rendered with the gbuffer film in its
# place, the AOVs of the same view.
render() {
  [ -s "$2" ] && return 0
  local full="$2.full.tmp.exr" part="$2.part.tmp.exr" scene=$1 tmp="" channels=(--ch "$keep")
  if grep -q '^Film "spectral"' "$1"; then
    case ${2##*/} in
      gbuffer*)
        # Beside the scene: its textures are found relative to it.
        tmp=${1%/*}/.gbuffer.$$.tmp.pbrt scene=$tmp
        sed 's/^Film "spectral" \(.*\)$/Film "gbuffer" \1 "string coordinatesystem" [ "camera" ]/' "$1" > "$tmp" ;;
      *) channels=() ;;
    esac
  fi
  "$pbrt" --quiet --nthreads "$threads" --spp "$3" --seed "$4" --outfile "$full" "$scene"
  [ -z "$tmp" ] || rm -f "$tmp"
  oiiotool --nosoftwareattrib "$full" "${channels[@]}" --eraseattrib Exif:ImageHistory -d half \
    --compression zip -o "$part"
  mv "$part" "$2"
  rm -f "$full"
}
