// The tuning table's rows ({parameter, type, vendor, name, value}), included by tuning.cpp; the rules are there.
// Hand rows first (the defaults per type), then the rows bench/tune.py derives from bench/results/<device>/
// (regenerate with `bench/tune.py --write`; `bench/tune.py --check` fails when they are stale).
// Where the values come from:
//   vec              bench_accuracy times a whole loss_and_gradient at widths 1 and the tuned one, bench_kernels
//                    each kernel: PoCL's pthread CPU device runs the float8 forms of the sincos/pupil kernels many
//                    times faster than scalar ones; GPUs coalesce best with one element per work-item.
//   refocus_*        bench_refocus: per-row segments of 256 pixels keep the accumulator in L1 on CPUs and still
//                    give a 1080-row image thousands of work-items; GPUs run one pixel per work-item.
//   band_run         bench_pruning: runs of 32 bins per work-item of the band passes.
//   partial_stride   work-items per row of the residual's compensated partial sums (C·rows·stride pairs summed
//                    on the host in double).
//   prune_max_fraction  bench_pruning: a pruned pupil's speed-up against its small grid's share of the pixels; the
//                    bar sits below the break-even (docs/pruning.md).
{"vec", "cpu", "", "", 8},
{"vec", "gpu", "", "", 1},
{"vec", "any", "", "pthread", 8},
{"refocus_vec", "cpu", "", "", 8},
{"refocus_vec", "gpu", "", "", 1},
{"refocus_segment", "any", "", "", 256},
{"refocus_per_row", "cpu", "", "", 1},
{"refocus_per_row", "gpu", "", "", 0},
{"band_run", "any", "", "", 32},
{"partial_stride", "any", "", "", 64},
{"prune_max_fraction", "any", "", "", 0.3},
// BEGIN bench/tune.py
// pocl-pthread-haswell-amd-epyc
// prune_max_fraction: pruning.json: faster at every pruned share (up to 0.278; the run's bar 0.3)
{"prune_max_fraction", "any", "", "pthread-haswell-AMD EPYC", 0.3},
// pocl-pthread-skylake-avx512-intel-r-xeon-r-processor
// vec: accuracy.json, float loss_and_gradient summed over clfft/fftw/vkfft: width 1 809 ms, width 8 627 ms
{"vec", "any", "", "pthread-skylake-avx512-Intel(R) Xeon(R) Processor", 8},
// prune_max_fraction: pruning.json: faster at every pruned share (up to 0.278; the run's bar 0.3)
{"prune_max_fraction", "any", "", "pthread-skylake-avx512-Intel(R) Xeon(R) Processor", 0.3},
// END bench/tune.py
