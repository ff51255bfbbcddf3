fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        mass_matrix { [1] }
        forces { -x }
        input_matrix { [1, 0] }
        outputs { z = x }
    }
}
