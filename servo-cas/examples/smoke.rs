use servo_cas::{Cas, Matrix};
fn main() {
    let mut c = Cas::new();
    let p = |c: &mut Cas, s: &str| c.parse(s).unwrap();
    let m = Matrix::from_rows(vec![
        vec![p(&mut c, "m1 + m2"), p(&mut c, "m2*cos(alpha)")],
        vec![p(&mut c, "m2*cos(alpha)"), p(&mut c, "m2")],
    ])
    .unwrap();
    let b = Matrix::from_rows(vec![vec![c.one()], vec![c.zero()]]).unwrap();
    let h = Matrix::from_rows(vec![vec![c.one(), p(&mut c, "cos(alpha)")]]).unwrap();
    let d = c.det(&m).unwrap();
    println!("det = {}", c.print(d));
    let x = c.solve(&m, &b).unwrap();
    println!("x = {} ; {}", c.print(x.get(0, 0)), c.print(x.get(1, 0)));
    let (xf, dd) = c.solve_fraction_free(&m, &b).unwrap();
    let hp = c.mat_mul(&h, &xf).unwrap();
    let pp = c.cancel_content(hp.get(0, 0), dd);
    let pp = c.simplify(pp);
    println!("P = {}", c.print(pp));
    let g = c.null_space(&h);
    println!("G = [{}, {}]", c.print(g.get(0, 0)), c.print(g.get(1, 0)));
    let m3 = Matrix::from_rows(vec![
        vec![p(&mut c, "a"), p(&mut c, "b"), p(&mut c, "c")],
        vec![p(&mut c, "d"), p(&mut c, "e"), p(&mut c, "f")],
        vec![p(&mut c, "g"), p(&mut c, "h"), p(&mut c, "i")],
    ])
    .unwrap();
    let d3 = c.det(&m3).unwrap();
    println!("det3 = {}", c.print(d3));
    let e = p(&mut c, "(x+1)^3 - x^3");
    let ex = c.expand(e).unwrap();
    println!("expand = {}", c.print(ex));
    let e = p(&mut c, "m2*sin(a)^2 + m2*cos(a)^2 + m1");
    let s = c.simplify(e);
    println!("simp = {}", c.print(s));
    let s = c.symbol("s");
    let e = p(&mut c, "(k1 + d1*s)*(k2+d2*s)");
    let up = c.univariate(e, s).unwrap();
    println!(
        "poly deg {:?}: {:?}",
        up.degree(),
        up.coeffs.iter().map(|x| c.print(*x)).collect::<Vec<_>>()
    );
}
