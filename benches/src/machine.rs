//! What the machine can do, measured in the same run as a benchmark: its CPU model, its
//! floating-point peak, its read bandwidth from a buffer of a given size and the latency of the
//! hotspot problem's step recurrence. The lower bounds of `benches/limits.rs` are stated in
//! these figures, so that a result reads as a percent of what this CPU allows.

use std::hint::black_box;
use std::time::Instant;

/// The CPU's model name with its family and model numbers (`/proc/cpuinfo` on Linux), e.g.
/// "AMD EPYC (family 26, model 2)", or "unknown CPU". The numbers tell apart the CPUs a bare
/// name does not: a virtual machine's "AMD EPYC" is a Zen 3 (family 25) on one host and a
/// Zen 5 (family 26) on another.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| describe_cpu(&info))
        .unwrap_or_else(|| "unknown CPU".to_owned())
}

/// The model name, family and model of the first processor of a `/proc/cpuinfo` text.
fn describe_cpu(info: &str) -> Option<String> {
    let field = |key: &str| {
        info.lines()
            .take_while(|line| !line.trim().is_empty())
            .filter_map(|line| line.split_once(':'))
            .find(|(name, _)| name.trim() == key)
            .map(|(_, value)| value.trim().to_owned())
    };
    let name = field("model name")?;
    Some(match (field("cpu family"), field("model")) {
        (Some(family), Some(model)) => format!("{name} (family {family}, model {model})"),
        _ => name,
    })
}

/// The widest vector instruction set the floating-point kernels dispatch to here.
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            return "AVX-512";
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return "AVX2 + FMA";
        }
        "x86-64 baseline"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH
    }
}

/// One line naming the machine, printed first by every benchmark binary so that a figure is
/// never read without its CPU.
pub fn machine_line() -> String {
    let threads = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!(
        "machine: {} ({}), {threads} logical CPUs",
        cpu_model(),
        instruction_set()
    )
}

/// Prints [`machine_line`].
pub fn print_machine() {
    println!("{}", machine_line());
}

/// The multiply-adds of one round of [`fma_chains`] (a multiple of [`PEAK_ACCUMULATORS`] times
/// the lanes of every instruction set: 1, 2, 4 and 8).
pub const PEAK_CHAINS: usize = 96;

/// The vector accumulators of [`fma_chains`]: enough independent chains to cover the
/// multiply-add latency of two FMA units (4 cycles on common cores: 8 chains), few enough to
/// stay in registers with the two operands where there are only 16 (AVX2). Sixty-four scalar
/// chains, as before 25 December 2026, were 16 vectors on AVX2 and spilled, so the peak was
/// measured low there.
pub const PEAK_ACCUMULATORS: usize = 12;

/// `rounds` rounds of [`PEAK_CHAINS`] fused multiply-adds on [`PEAK_ACCUMULATORS`] independent
/// vector accumulators, compiled for the best instruction set the machine has (AVX-512 or
/// AVX2 + FMA on x86-64).
pub fn fma_chains(rounds: usize) -> f64 {
    struct Chains(usize);
    impl pulp::WithSimd for Chains {
        type Output = f64;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> f64 {
            let lanes = size_of::<S::f64s>() / size_of::<f64>();
            let per_round = PEAK_CHAINS / (lanes * PEAK_ACCUMULATORS);
            let factor = simd.splat_f64s(black_box(0.999_999_9));
            let offset = simd.splat_f64s(black_box(1e-9));
            let mut accumulators = [simd.splat_f64s(1.0); PEAK_ACCUMULATORS];
            for _ in 0..self.0 * per_round {
                for value in accumulators.iter_mut() {
                    *value = simd.mul_add_f64s(*value, factor, offset);
                }
            }
            accumulators
                .iter()
                .map(|&value| simd.reduce_sum_f64s(value))
                .sum()
        }
    }
    pulp::Arch::new().dispatch(Chains(rounds))
}

/// The best of `repeats` timings of `run` (seconds).
pub fn best_seconds(repeats: usize, mut run: impl FnMut()) -> f64 {
    (0..repeats.max(1))
        .map(|_| {
            let start = Instant::now();
            run();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The fused multiply-add peak of one core (GFlop/s, two flops per multiply-add).
pub fn fma_peak_gflops() -> f64 {
    let rounds = 200_000;
    let seconds = best_seconds(7, || {
        black_box(fma_chains(black_box(rounds)));
    });
    2.0 * (PEAK_CHAINS * rounds) as f64 / seconds / 1e9
}

/// The read bandwidth (GB/s) of one core from a buffer of `bytes` bytes read again and again,
/// so that it stays in the cache level of that size: vector loads summed into independent
/// accumulators.
pub fn read_bandwidth_gbs(bytes: usize) -> f64 {
    struct Sum<'a>(&'a [f64]);
    impl pulp::WithSimd for Sum<'_> {
        type Output = f64;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> f64 {
            let (head, _) = S::as_simd_f64s(self.0);
            let mut acc = [simd.splat_f64s(0.0); 8];
            for chunk in head.chunks_exact(8) {
                for (acc, &value) in acc.iter_mut().zip(chunk) {
                    *acc = simd.add_f64s(*acc, value);
                }
            }
            acc.iter().map(|&v| simd.reduce_sum_f64s(v)).sum()
        }
    }
    let values: Vec<f64> = (0..bytes / 8).map(|i| (i % 7) as f64).collect();
    let passes = (256 << 20) / bytes.max(1) + 1;
    // One pass first, so that the buffer is in the cache it fits.
    black_box(pulp::Arch::new().dispatch(Sum(&values)));
    let seconds = best_seconds(5, || {
        for _ in 0..passes {
            black_box(pulp::Arch::new().dispatch(Sum(black_box(&values))));
        }
    });
    (passes * values.len() * 8) as f64 / seconds / 1e9
}

/// Time per step (nanoseconds) of the hotspot problem's recurrence on a straight primitive
/// alone: the position advanced along a fixed heading, two independent sums whose every step
/// needs the last one's result.
pub fn straight_step_ns() -> f64 {
    let steps = 2_000_000;
    let (cos_heading, sin_heading) = (black_box(0.8f64), black_box(0.6f64));
    let seconds = best_seconds(7, || {
        let (mut x, mut y) = (black_box(0.0f64), black_box(0.0f64));
        for _ in 0..steps {
            x += cos_heading;
            y += sin_heading;
        }
        black_box((x, y));
    });
    seconds / steps as f64 * 1e9
}

/// Time per step (nanoseconds) of the hotspot problem's recurrence alone: a heading kept as
/// its cosine and sine, rotated by the steering every step, and the position advanced along
/// it. Each step needs the last one's heading, so a trajectory's points cannot be computed
/// faster than this, one after another.
pub fn rotation_step_ns() -> f64 {
    let steps = 2_000_000;
    let (cos_steer, sin_steer) = (black_box(0.05f64.cos()), black_box(0.05f64.sin()));
    let seconds = best_seconds(7, || {
        let (mut cos_heading, mut sin_heading) = (black_box(1.0f64), black_box(0.0f64));
        let (mut x, mut y) = (0.0f64, 0.0f64);
        for _ in 0..steps {
            let c = cos_heading * cos_steer - sin_heading * sin_steer;
            let s = sin_heading * cos_steer + cos_heading * sin_steer;
            cos_heading = c;
            sin_heading = s;
            x += c;
            y += s;
        }
        black_box((x, y));
    });
    seconds / steps as f64 * 1e9
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_is_named_with_its_family_and_model() {
        let info = "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 26\nmodel\t\t: 2\n\
                    model name\t: AMD EPYC\nstepping\t: 1\n\nprocessor\t: 1\ncpu family\t: 25\n";
        assert_eq!(
            describe_cpu(info).as_deref(),
            Some("AMD EPYC (family 26, model 2)")
        );
        assert_eq!(
            describe_cpu("model name\t: Some CPU\n").as_deref(),
            Some("Some CPU")
        );
        assert_eq!(describe_cpu("processor\t: 0\n"), None);
    }
}
