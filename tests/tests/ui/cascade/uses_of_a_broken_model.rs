// A model with one mistake (`mm`), used the way a crate uses a model: only the spanned
// error is reported, not "cannot find type" errors at every use.
use servo_runtime::Dae;

servo_derive::servo_model! {
    model M {
        parameters { m = 1.0 }
        coordinates { x }
        inputs { F }
        kinetic_energy = mm / 2 * der(x)^2;
        generalized_forces { x = F }
        outputs { z = x }
    }
}

fn main() {
    let p = M { m: 2.0 };
    let dae: MOriginal = p.original();
    let _ = dae.dimension();
    let _ = (MOriginal::N, MOriginal::UNKNOWNS, M::ANALYSIS.dae_index, M::COORDINATES);
    let _ = p.extended().map(|e| *e.params());
    let _ = M::default().substituted();
}
