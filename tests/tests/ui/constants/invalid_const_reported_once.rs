fn main() {}

servo_derive::servo_model! {
    model M {
        const f = 100000;
        coordinates { x[f] }
        inputs { F }
        kinetic_energy = sum(i in 1..=f, der(x[i])^2 / 2);
        generalized_forces { x[f] = F }
        outputs { z = x[1] }
    }
}
