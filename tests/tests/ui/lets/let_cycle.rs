fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        let a = 2 * a + x;
        kinetic_energy = der(x)^2 / 2;
        potential_energy = a^2;
        generalized_forces { x = F }
        outputs { z = x }
    }
}
