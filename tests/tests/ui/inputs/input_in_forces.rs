fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        mass_matrix { [1] }
        forces { -x + F^2 }
        input_matrix { [1] }
        outputs { z = x }
    }
}
