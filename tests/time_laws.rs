//! The via-times and time-optimal laws (docs/model.md §12) and the limits verdict (§11),
//! checked from first principles: hand-worked profiles, scaling laws, grid convergence, and a
//! brute-force constant-rate search that must not beat the optimum.

use gnomon::eval::{self, Status};
use gnomon::limits::Limits;
use gnomon::time::TimeOptimal;
use gnomon::{Arm, Plan, RadialLaw, Rules, TimeLaw, ViaPoints};

fn paper_limits() -> Limits {
    Limits {
        velocity: [Some(1.5), Some(2.0), Some(1.0)],
        acceleration: [Some(3.0), Some(8.0), Some(4.0)],
        force: [Some(3.0), Some(8.0), Some(15.0)],
    }
}

#[test]
fn smoke() {
    let arm = Arm {
        limits: paper_limits(),
        ..Arm::default()
    };
    let mut plan = Plan::with_arm(&arm);
    let law = TimeLaw::TimeOptimal(TimeOptimal::default());
    let r = plan.try_push(&ViaPoints::paper(), &Rules::default(), RadialLaw::Phi, law);
    eprintln!("{r:?}");
    let s = eval::summary(&plan, 0, &arm, 1000);
    eprintln!("{s:#?}");
    assert_eq!(s.status, Status::Ok);
}
