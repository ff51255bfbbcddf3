fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        kinetic_energy = der(x)^2 / 2;
        potential_energy = 1 - coss(x);
        generalized_forces { x = F }
        outputs { z = x }
    }
}
