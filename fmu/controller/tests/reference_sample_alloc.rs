//! `Reference::sample` runs in the control loop (about `Np` calls per step): it must not touch
//! the heap. A counting global allocator, per thread, checks it.

use quad_controller::{Reference, ReferenceConfig, Tuning};
use quad_model::QuadParams;

#[global_allocator]
static GLOBAL: alloc_count::Counting = alloc_count::Counting;

#[test]
fn sample_does_not_allocate() {
    let model = QuadParams::default();
    let plain = Reference::new(&ReferenceConfig::default(), &model).unwrap();
    let cfg = ReferenceConfig::for_tuning(&Tuning::default_tuning(), &model).unwrap();
    let bound_aware = Reference::new(&cfg, &model).unwrap();
    let (sum, n) = alloc_count::counted(|| {
        let mut sum = 0.0;
        for r in [&plain, &bound_aware] {
            for k in -10..1100 {
                let s = r.sample(k as f64 * 0.01);
                sum += s.eta_ddot[0] + s.thrust;
            }
        }
        sum
    });
    assert!(sum.is_finite());
    // The counter does count.
    let (v, one) = alloc_count::counted(|| std::hint::black_box(vec![sum; 4]));
    assert_eq!(one.allocs, 1, "{v:?}");
    assert_eq!(n.allocs, 0, "sample allocated {} times", n.allocs);
}
