//! A loop for profilers: 200 sets x 1,000 samples of 8 via-points, summary path, one thread.
use gnomon::generate::Generator;
use gnomon::{eval, Arm, Plan, RadialLaw, Rules, TimeLaw};
fn main() {
    let arm = Arm::default();
    let g = Generator::new(1, 8, &arm);
    let mut plan = Plan::new();
    for i in 0..200 {
        plan.push(
            &g.set(i).unwrap(),
            &Rules::default(),
            RadialLaw::Phi,
            TimeLaw::default(),
        )
        .unwrap();
    }
    let mut acc = 0.0;
    for _ in 0..20 {
        acc += eval::summaries_serial(&plan, &arm, 1000)
            .unwrap()
            .iter()
            .map(|s| s.energy)
            .sum::<f64>();
    }
    println!("{acc}");
}
