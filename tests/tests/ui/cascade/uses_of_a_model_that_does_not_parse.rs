// A syntax error: the model's name still exists, so its uses add no errors.
servo_derive::servo_model! {
    model M {
        parameters { m = 1.0 }
        coordinates { x }
        kinetic_energy = m / 2 * der(x)^^2;
    }
}

fn main() {
    let _ = M::default().original();
}
