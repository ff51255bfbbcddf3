fn main() {}

servo_derive::servo_model! {
    model M {
        coordinates { a }
        inputs { T }
        body link { mass = 1, inertia = 0.1, position = (cos(a), sin(a)), rotation = rotz(a) }
        generalized_forces { a = T }
        outputs { z = a }
    }
}
