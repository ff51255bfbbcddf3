fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { x }
        inputs { F }
        point p { mass = 1, position = (x, 0), inertia = 2 }
        generalized_forces { x = F }
        outputs { z = x }
    }
}
