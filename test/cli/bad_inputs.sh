#!/usr/bin/env bash
# The bad-input catalogue (docs/bad-inputs.md), command-line half: each `row` runs holocl with one bad input and
# checks the exact first line of stderr, a non-zero exit, and that no output (or temporary) was left. Rows run with
# HOLOCL_DEVICE set to a name no device has: an error raised after device selection would say so instead of the
# expected line, so passing proves the input was refused before any device work. Usage: bad_inputs.sh HOLOCL WORKDIR
set -u
holocl=$1
work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
source "$(dirname "${BASH_SOURCE[0]}")/lib.bash"

nodev=__no_such_device__
# row ID EXPECTED OUTPUT CMD...: exit non-zero, first stderr line == EXPECTED, OUTPUT absent, no *.tmp left.
row() {
  local id=$1 expected=$2 out=$3
  shift 3
  rm -rf "$out"
  HOLOCL_DEVICE=$nodev "$@" >"$id.out" 2>"$id.err"
  local rc=$?
  [ $rc -ne 0 ] || fail "$id exited 0"
  local got
  # Before the device, the error is all there is; after it, progress lines may precede the error line.
  if [ "$nodev" = __no_such_device__ ]; then got=$(head -n 1 "$id.err"); else got=$(grep -m 1 ': error: ' "$id.err"); fi
  [ "$got" = "$expected" ] || fail "$id: expected  '$expected'
        got       '$got'"
  [ ! -e "$out" ] || fail "$id left $out behind"
  find . -name '*.tmp' | grep -q . && fail "$id left a temporary file"
}
# device_row: the same for inputs that can only be checked once a device exists (HOLOCL_DEVICE unchanged).
device_row() {
  local saved=$nodev
  nodev=${HOLOCL_DEVICE:-}
  row "$@"
  nodev=$saved
}

cat >optics.json <<'JSON'
{"slm": {"rows": 32, "cols": 48}}
JSON
echo '{"slm": {"rows": 32, "cols": 48}, "wavelengths_nm": [520]}' >grey.json
ok setup_phase phase.exr "$holocl" phase --optics optics.json --out phase.exr
ok setup_lf lf.exr "$holocl" scene --builtin plane --views 3 --size 32x48 --out lf.exr
echo "a regular file" >file.txt

# C: the command line itself
row C1 "usage: holocl <verb> [options]   (holocl <verb> --help for each verb's options)" x "$holocl"
row C2 "holocl: unknown verb 'frobnicate'" x "$holocl" frobnicate
row C3 "holocl view: error: --colour: unknown option for 'holocl view' (see --help)" o.exr \
  "$holocl" view --phase phase.exr --pupil d=2 --colour red --out o.exr
row C4 "holocl view: error: --out: expects a value" o.exr "$holocl" view --phase phase.exr --pupil d=2 --out
row C5 "holocl view: error: --pupil: given more than once" o.exr \
  "$holocl" view --phase phase.exr --pupil d=2 --pupil d=3 --out o.exr
row C6 "holocl view: error: --phase: is required for 'holocl view'" o.exr "$holocl" view --pupil d=2 --out o.exr
row C7 "holocl view: error: view: unexpected argument 'phase.exr'; options start with --" o.exr \
  "$holocl" view phase.exr --pupil d=2 --out o.exr
row C8 "holocl optimize: error: --no-eval: is a flag and takes no value" run \
  "$holocl" optimize --builtin layers --size 32x48 --no-eval=yes --out run
row C9 "holocl optimize: error: --iterations: expected an integer, got '1e3'" run \
  "$holocl" optimize --builtin layers --size 32x48 --iterations 1e3 --out run
row C10 "holocl optimize: error: --iterations: expected an integer in [1, 100000000], got 0" run \
  "$holocl" optimize --builtin layers --size 32x48 --iterations 0 --out run
row C11 "holocl optimize: error: --pupils: expected an integer in [1, 64], got 65" run \
  "$holocl" optimize --builtin layers --size 32x48 --pupils 65 --out run
row C12 "holocl optimize: error: --lr: expected a finite number, got 'nan'" run \
  "$holocl" optimize --builtin layers --size 32x48 --lr nan --out run
# Regression: the bound used to print as "[0.000000, 1000000.000000]", so 0 looked allowed.
row C13 "holocl optimize: error: --lr: expected a number in [1e-12, 1e+06], got 0" run \
  "$holocl" optimize --builtin layers --size 32x48 --lr 0 --out run
row C14 "holocl optimize: error: --seed: expected an integer in [0, 4611686018427387904], got -1" run \
  "$holocl" optimize --builtin layers --size 32x48 --seed -1 --out run
row C15 "holocl optimize: error: --size: expected integers in [16, 16384], got '10x10'" run \
  "$holocl" optimize --builtin layers --size 10x10 --out run
row C16 "holocl optimize: error: --size: expected HxW (e.g. 1080x1920), got '48'" run \
  "$holocl" optimize --builtin layers --size 48 --out run
row C17 "holocl optimize: error: --views: expected integers in [2, 64], got '1'" run \
  "$holocl" optimize --builtin layers --size 32x48 --views 1 --out run
row C18 "holocl optimize: error: --z-range: MIN must not exceed MAX, got '5:1'" run \
  "$holocl" optimize --builtin layers --size 32x48 --z-range 5:1 --out run
row C19 "holocl optimize: error: --z-range: expected MIN:MAX with finite numbers, got '0:inf'" run \
  "$holocl" optimize --builtin layers --size 32x48 --z-range 0:inf --out run
row C20 "holocl optimize: error: --precision: expected float or double, got 'half'" run \
  "$holocl" optimize --builtin layers --size 32x48 --precision half --out run
row C21 "holocl optimize: error: --fft: unknown FFT backend 'cufft'; expected auto, clfft, vkfft or fftw" run \
  "$holocl" optimize --builtin layers --size 32x48 --fft cufft --out run
row C22 "holocl optimize: error: --method: unknown method 'sgd'; expected slfh, focal-stack or stft" run \
  "$holocl" optimize --builtin layers --size 32x48 --method sgd --out run
row C23 "holocl optimize: error: --builtin: unknown scene 'forest'; built-in scenes: layers cards targets plane" run \
  "$holocl" optimize --builtin forest --size 32x48 --out run
row C24 "holocl optimize: error: --lightfield/--builtin: give exactly one of --lightfield FILE and --builtin NAME" run \
  "$holocl" optimize --builtin layers --lightfield lf.exr --out run
row C25 "holocl optimize: error: --resume: no such checkpoint: gone.bin" run \
  "$holocl" optimize --builtin layers --size 32x48 --resume gone.bin --out run
row C26 "holocl optimize: error: --out: '$PWD/file.txt' is not a folder" file.txt/run \
  "$holocl" optimize --builtin layers --size 32x48 --out file.txt/run
# Regression: an unwritable --checkpoint used to fail at the first save, after 50 iterations, losing the run.
row C27 "holocl optimize: error: --checkpoint: the folder 'nodir' of 'nodir/ck.bin' does not exist" run \
  "$holocl" optimize --builtin layers --size 32x48 --checkpoint nodir/ck.bin --out run
# Regression: view/phase/evaluate found a missing output folder only when writing, after the computation.
row C28 "holocl view: error: --out: the folder 'nodir' of 'nodir/o.exr' does not exist" nodir/o.exr \
  "$holocl" view --phase phase.exr --pupil d=2 --out nodir/o.exr
row C29 "holocl view: error: --out: the folder 'file.txt' of 'file.txt/o.exr' does not exist" file.txt/o.exr \
  "$holocl" view --phase phase.exr --pupil d=2 --out file.txt/o.exr
mkfifo fifo.exr
row C30 "holocl view: error: --out: 'fifo.exr' exists and is not a regular file" o.exr \
  "$holocl" view --phase phase.exr --pupil d=2 --out fifo.exr
[ -p fifo.exr ] || fail "C30: the FIFO was replaced"
row C31 "holocl evaluate: error: --views-png: the folder 'nodir' of 'nodir/v.png' does not exist" e.json \
  "$holocl" evaluate --phase phase.exr --builtin layers --size 32x48 --views-png nodir/v.png --out e.json
row C32 "holocl phase: error: --sigma: expected a number in [0, 1000], got -1" p.exr \
  "$holocl" phase --optics optics.json --sigma -1 --out p.exr
row C33 "holocl optimize: error: --eval-count: expected an integer in [1, 1000], got 0" run \
  "$holocl" optimize --builtin layers --size 32x48 --eval-count 0 --out run
row C34 "holocl optimize: error: --plateau-tol: expected a number in [1e-12, 1], got 0" run \
  "$holocl" optimize --builtin layers --size 32x48 --plateau-tol 0 --out run
row C35 "holocl view: error: --pupil: z must be within ±1e6 mm (1 km), got 1e+300" o.exr \
  "$holocl" view --phase phase.exr --pupil z=1e300,d=2 --out o.exr
row C36 "holocl view: error: phase.exr: is 32×48 but the optics' SLM is 16×48" o.exr \
  "$holocl" view --phase phase.exr --optics <(echo '{"slm": {"rows": 16, "cols": 48}}') --pupil d=2 --out o.exr
row C37 "holocl view: error: phase.exr: has channels [ R G B ] but the optics expect [ Y ]" o.exr \
  "$holocl" view --phase phase.exr --optics grey.json --pupil d=2 --out o.exr
row C38 "holocl optimize: error: --optics: built-in scenes are RGB (3 wavelengths) or grey (1); got 2" run \
  "$holocl" optimize --builtin layers --size 32x48 \
  --optics <(echo '{"wavelengths_nm": [520, 640]}') --out run

# F: frames and spectral lines
row F1 "holocl optimize: error: --frames: expected an integer in [1, 64], got 0" run \
  "$holocl" optimize --builtin layers --size 32x48 --frames 0 --out run
row F2 "holocl optimize: error: --frames: expected an integer in [1, 64], got 65" run \
  "$holocl" optimize --builtin layers --size 32x48 --frames 65 --out run
row F3 "holocl optimize: error: --pupil-diameters: expected diameters 0 < MIN ≤ MAX ≤ E_b = 22 mm (the blue eyebox), got 0:3" \
  run "$holocl" optimize --builtin layers --size 32x48 --pupil-diameters 0:3 --out run
row F4 "holocl optimize: error: --pupil-diameters: expected diameters 0 < MIN ≤ MAX ≤ E_b = 22 mm (the blue eyebox), got 3:50" \
  run "$holocl" optimize --builtin layers --size 32x48 --pupil-diameters 3:50 --out run
row F5 "holocl optimize: error: --pupil-diameters: expected MIN:MAX, got '3'" run \
  "$holocl" optimize --builtin layers --size 32x48 --pupil-diameters 3 --out run
row F6 "holocl view: error: --frame: phase.exr holds 1 frame(s): expected 0 to 0, got 1" o.exr \
  "$holocl" view --phase phase.exr --pupil d=2 --frame 1 --out o.exr
echo '{"spectrum": {"fwhm_nm": [-2, 2, 2], "lines": 3}}' >spectrum.json
row F7 "holocl optimize: error: spectrum.json: optics.spectrum.fwhm_nm[0]: expected a finite bandwidth ≥ 0 nm, got -2" \
  run "$holocl" optimize --builtin layers --size 32x48 --optics spectrum.json --out run
row F8 "holocl optimize: error: --pupil-centres: expected inside or clamped, got 'edge'" run \
  "$holocl" optimize --builtin layers --size 32x48 --pupil-centres edge --out run

# Q: the SLM model
row Q1 "holocl optimize: error: --quantize: expected auto, none, ste, gumbel, soft or reflect, got 'round'" run \
  "$holocl" optimize --builtin layers --size 32x48 --quantize round --out run
row Q3 "holocl optimize: error: --scale-fit: expected learned or pupil, got 'each'" run \
  "$holocl" optimize --builtin layers --size 32x48 --scale-fit each --out run
row Q4 "holocl optimize: error: --loss-blur: expected a number in [0, 8], got 9" run \
  "$holocl" optimize --builtin layers --size 32x48 --loss-blur 9 --out run
row M1 "holocl optimize: error: --split: expected pupils or frames, got 'ranks'" run \
  "$holocl" optimize --builtin layers --size 32x48 --split ranks --out run
echo '{"slm": {"bits": 4, "fringing": {"sigma_px": 4.5}}}' >fringing.json
row Q2 "holocl optimize: error: fringing.json: optics.slm.fringing.sigma_px: expected σ in pixels with 0 ≤ σ ≤ 4, got 4.5" \
  run "$holocl" optimize --builtin layers --size 32x48 --optics fringing.json --out run

# V: environment variables, read when the device and its kernels are set up
row V1 "holocl view: error: HOLOCL_DEVICE=$nodev: no OpenCL device's platform or device name contains this text; devices that exist:" \
  o.exr "$holocl" view --phase phase.exr --pupil d=2 --out o.exr
HOLOCL_VEC=3 device_row V2 "holocl view: error: HOLOCL_VEC=3: expected a vector width of 1, 2, 4 or 8" o.exr \
  "$holocl" view --phase phase.exr --pupil d=2 --out o.exr
HOLOCL_FFT=cufft device_row V3 "holocl view: error: HOLOCL_FFT: unknown FFT backend 'cufft'; expected auto, clfft, vkfft or fftw" \
  o.exr "$holocl" view --phase phase.exr --pupil d=2 --out o.exr

# K: checkpoints, read by the optimizer after the device is set up
ok setup_ck run0/metrics.json "$holocl" optimize --builtin layers --size 32x48 --views 3 --iterations 2 --pupils 1 \
  --probe-every 0 --no-eval --checkpoint ck.bin --out run0
head -c 100 ck.bin >ck_trunc.bin
device_row K7 "holocl optimize: error: ck_trunc.bin: checkpoint is truncated" run \
  "$holocl" optimize --builtin layers --size 32x48 --views 3 --iterations 4 --pupils 1 --probe-every 0 --no-eval \
  --resume ck_trunc.bin --out run

# D: display calibration (probes, capture, calibrate); the library half is test_bad_inputs/calibration.
row D13 "holocl probes: error: --count: expected an integer in [1, 10000], got 0" cal \
  "$holocl" probes --optics grey.json --count 0 --out cal
row D14 "holocl probes: error: --foci: expected comma-separated numbers in mm, got 'x'" cal \
  "$holocl" probes --optics grey.json --foci 0,x --out cal
row D15 "holocl capture: error: missing.json: cannot read the capture manifest (expected captures.json as \`holocl probes\` writes it)" x \
  "$holocl" capture --optics grey.json --manifest missing.json
row D16 "holocl calibrate: error: --fit: unknown term 'lens': expected a comma-separated list of zernike, zero-order, illumination, offset, focus, map (or none)" fitted.json \
  "$holocl" calibrate --manifest missing.json --optics grey.json --fit zernike,lens --out fitted.json
row D17 "holocl capture: error: --bits: expected an integer in [8, 16], got 20" x \
  "$holocl" capture --optics grey.json --manifest missing.json --bits 20
ok setup_probes cal_plain/captures.json "$holocl" probes --optics grey.json --count 1 --out cal_plain
row D18 "holocl calibrate: error: --register: the manifest has no registration shot: expected one from \`holocl probes --pattern dots\`, its capture taken by the same camera" fitted.json \
  "$holocl" calibrate --manifest cal_plain/captures.json --optics grey.json --register --out fitted.json
row D19 "holocl capture: error: --warp: expected 6 (affine) or 9 (homography) numbers, got 3" x \
  "$holocl" capture --optics grey.json --manifest cal_plain/captures.json --warp 1,0,0
row D20 "holocl probes: error: --pattern: expected random or dots, got 'grid'" cal \
  "$holocl" probes --optics grey.json --pattern grid --out cal
row D21 "holocl calibrate: error: --start: expected shifts or nominal, got 'zero'" fitted.json \
  "$holocl" calibrate --manifest missing.json --optics grey.json --start zero --out fitted.json

finish
