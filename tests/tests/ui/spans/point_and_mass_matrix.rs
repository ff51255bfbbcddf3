fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        mass_matrix { [1] }
        forces { 0 }
        input_matrix { [1] }
        point p { mass = 1, position = (x, 0) }
        outputs { z = x }
    }
}
