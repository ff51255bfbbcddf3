fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x1, x2 }
        inputs { F }
        mass_matrix {
            [1, 0],
            [0],
        }
        forces { 0, 0 }
        input_matrix { [1], [0] }
        outputs { z = x1 }
    }
}
