fn main() {}

servo_derive::servo_model! {
    model M {
        parameters { g = 9.81 }
        coordinates { a }
        inputs { T }
        point bob { mass = 1, position = (sin(a), -cos(a)) }
        gravity = (0, 0, -g);
        generalized_forces { a = T }
        outputs { z = a }
    }
}
