mod ckks_support;
use ckks_support::*;
use flatcrypt::ckks::*;

#[test]
fn smoke() {
    let mut k = Kit::new(Params::insecure_test(), &[1, -1, 3]);
    let n = k.params.slots();
    let (a, b) = (values(n, 1), values(n, 2));
    let pt = k.enc.encode(&a, 3, k.params.default_scale()).unwrap();
    println!(
        "encode: {:.1}",
        precision_bits(&k.enc.decode(&pt).unwrap(), &a)
    );
    let ca = k.encrypt(&a);
    let cb = k.encrypt(&b);
    println!("encrypt: {:.1}", precision_bits(&k.decrypt(&ca), &a));
    let s = k.ske.encrypt(&pt).unwrap();
    println!("sym: {:.1}", precision_bits(&k.decrypt(&s), &a));
    let sum: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + y).collect();
    println!(
        "add: {:.1}",
        precision_bits(&k.decrypt(&k.ev.add(&ca, &cb).unwrap()), &sum)
    );
    let prod: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x * y).collect();
    let m = k.ev.mul_relin_rescale(&ca, &cb).unwrap();
    println!(
        "mul: {:.1} level {} scale {}",
        precision_bits(&k.decrypt(&m), &prod),
        m.level(),
        m.scale().log2()
    );
    let r = k.ev.rotate(&ca, 1).unwrap();
    let rot: Vec<f64> = (0..n).map(|i| a[(i + 1) % n]).collect();
    println!("rot: {:.1}", precision_bits(&k.decrypt(&r), &rot));
    let c = k.ev.conjugate(&ca).unwrap();
    println!("conj: {:.1}", precision_bits(&k.decrypt(&c), &a));
    let mix = k.ev.add(&m, &ca).unwrap();
    let want: Vec<f64> = prod.iter().zip(&a).map(|(x, y)| x + y).collect();
    println!(
        "mix: {:.1} level {}",
        precision_bits(&k.decrypt(&mix), &want),
        mix.level()
    );
}
