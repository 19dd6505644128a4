#!/usr/bin/env bash
# holocl scene / holocl refocus from the command line: outputs, exit codes, errors that name the bad input, and no
# output file after a failure. Usage: lightfield.sh HOLOCL WORKDIR
set -u
holocl=$1
work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
source "$(dirname "${BASH_SOURCE[0]}")/lib.bash"

ok scene lf.exr "$holocl" scene --builtin layers --views 5 --size 48x64 --seed 3 --out lf.exr
grep -q "peak RSS" scene.err || fail "scene does not report peak memory"
grep -q "total" scene.err || fail "scene does not report its time"
ok scene_rect lf35.exr "$holocl" scene --builtin cards --views 3x5 --size 40x40 --out lf35.exr
ok scene_plane plane.exr "$holocl" scene --builtin plane --depth 2.5 --views 3 --size 32x32 --compression zip --out plane.exr
ok refocus t.exr "$holocl" refocus --lightfield lf.exr --pupil x=1,y=-0.5,z=6,d=5 --out t.exr
grep -q "views touched" refocus.err || fail "refocus does not report the views it used"
grep -q "peak RSS" refocus.err || fail "refocus does not report peak memory"
ok refocus_double td.exr "$holocl" refocus --lightfield lf.exr --pupil x=0,y=0,z=0,d=3 --precision double --border zero --out td.exr

cat >grey.json <<'JSON'
{"slm": {"rows": 48, "cols": 64}, "wavelengths_nm": [520]}
JSON
cat >other.json <<'JSON'
{"slm": {"rows": 48, "cols": 80}}
JSON
ok scene_grey g.exr "$holocl" scene --builtin targets --views 3 --size 48x64 --optics grey.json --out g.exr
cat >rgb.json <<'JSON'
{"slm": {"rows": 48, "cols": 64}}
JSON
ok refocus_grey_rgb tg.exr "$holocl" refocus --lightfield g.exr --optics rgb.json --pupil x=0,y=0,z=0,d=3 --out tg.exr
grep -q "replicated" refocus_grey_rgb.err || fail "a grey light field for RGB optics is not reported as replicated"

bad scene_name "--builtin" x.exr "$holocl" scene --builtin nope --views 5 --size 48x64 --out x.exr
bad scene_size "--size" x.exr "$holocl" scene --builtin layers --views 5 --size 48 --out x.exr
bad scene_views "--views" x.exr "$holocl" scene --builtin layers --views 1 --size 48x64 --out x.exr
bad scene_optics "missing.json" x.exr "$holocl" scene --builtin layers --views 5 --size 48x64 --optics missing.json --out x.exr
bad scene_outdir "no/such" no/such/x.exr "$holocl" scene --builtin layers --views 3 --size 32x32 --out no/such/x.exr
bad refocus_outdir "--out" no/such/t.exr "$holocl" refocus --lightfield lf.exr --pupil d=3 --out no/such/t.exr
mkdir -p adir
bad refocus_outfolder "--out" adir/x.exr "$holocl" refocus --lightfield lf.exr --pupil d=3 --out adir
bad refocus_missing "missing.exr" x.exr "$holocl" refocus --lightfield missing.exr --pupil x=0,y=0,z=0,d=3 --out x.exr
bad refocus_pupil "--pupil" x.exr "$holocl" refocus --lightfield lf.exr --pupil x=0,y=0,z=0,d=0 --out x.exr
bad refocus_outside "--pupil" x.exr "$holocl" refocus --lightfield lf.exr --pupil x=40,y=0,z=0,d=3 --out x.exr
bad refocus_border "--border" x.exr "$holocl" refocus --lightfield lf.exr --pupil d=3 --border nope --out x.exr
bad refocus_channels "1 wavelength" x.exr "$holocl" refocus --lightfield lf.exr --optics grey.json --pupil d=3 --out x.exr
bad refocus_fov "light field" x.exr "$holocl" refocus --lightfield lf.exr --optics other.json --pupil d=3 --out x.exr
head -c 3000 lf.exr >trunc.exr
bad refocus_truncated "trunc.exr" x.exr "$holocl" refocus --lightfield trunc.exr --pupil d=3 --out x.exr
echo "not an exr" >text.exr
bad refocus_text "text.exr" x.exr "$holocl" refocus --lightfield text.exr --pupil d=3 --out x.exr

if [ $failures -ne 0 ]; then echo "$failures failure(s)"; exit 1; fi
echo "all lightfield CLI checks passed"
