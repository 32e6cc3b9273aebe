//! CalculiX-compatible `.dat` output (`*NODE PRINT` blocks of U and RF, with RF totals): the
//! format of ccx 2.20's `printoutnode.f`, so the built-in results can be compared file by file.

use std::fmt::Write;

/// Fortran `1p,e13.6` field: `-9.138602E-03`, width 13; a 3-digit exponent drops the `E`.
pub fn fortran_e(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{:>13}", if v.is_finite() { "0.000000E+00".to_string() } else { "NaN".to_string() });
    }
    let s = format!("{:.6E}", v); // e.g. -9.138602E-3
    let (mant, exp) = s.split_once('E').unwrap_or((&s, "0"));
    let e: i32 = exp.parse().unwrap_or(0);
    let body = if e.abs() >= 100 {
        format!("{mant}{}{:03}", if e < 0 { '-' } else { '+' }, e.abs())
    } else {
        format!("{mant}E{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
    };
    format!("{body:>13}")
}

/// One displacement block: header, blank line, one `(i10,1p,3(1x,e13.6))` row per node;
/// rows flagged local (a `*TRANSFORM`ed node printed with GLOBAL=NO) end in ` L`.
pub fn displacement_block(out: &mut String, set: &str, time: f64, rows: &[(i64, [f64; 3], bool)]) {
    node_block(out, "displacements (vx,vy,vz)", set, time, rows)
}

/// One RF block (ccx's "forces"), rows as in [`displacement_block`].
pub fn force_block(out: &mut String, set: &str, time: f64, rows: &[(i64, [f64; 3], bool)]) {
    node_block(out, "forces (fx,fy,fz)", set, time, rows)
}

/// The `TOTALS=YES|ONLY` line of an RF print: the sum over the set, `(7x,1p,3(e13.6,1x))` without the last blank.
pub fn force_total(out: &mut String, set: &str, time: f64, total: [f64; 3]) {
    let _ = writeln!(out);
    let _ = writeln!(out, " total force (fx,fy,fz) for set {} and time {}", set.to_ascii_uppercase(), fortran_e14(time));
    let _ = writeln!(out);
    let _ = writeln!(out, "       {} {} {}", fortran_e(total[0]), fortran_e(total[1]), fortran_e(total[2]));
}

fn node_block(out: &mut String, what: &str, set: &str, time: f64, rows: &[(i64, [f64; 3], bool)]) {
    let _ = writeln!(out);
    let _ = writeln!(out, " {what} for set {} and time {}", set.to_ascii_uppercase(), fortran_e14(time));
    let _ = writeln!(out);
    for (id, u, local) in rows {
        let _ = writeln!(out, "{:>10} {} {} {}{}", id, fortran_e(u[0]), fortran_e(u[1]), fortran_e(u[2]), if *local { " L" } else { "" });
    }
}

/// Fortran `E14.7`: ` 0.1000000E+01`.
pub fn fortran_e14(v: f64) -> String {
    if v == 0.0 {
        return " 0.0000000E+00".into();
    }
    let e = v.abs().log10().floor() as i32 + 1;
    let mut m = v / 10f64.powi(e);
    let mut e = e;
    if m.abs() >= 1.0 {
        m /= 10.0;
        e += 1;
    }
    let ms = format!("{:.7}", m.abs());
    let ms = ms.trim_start_matches('0');
    format!("{:>14}", format!("{}0{}E{}{:02}", if v < 0.0 { "-" } else { "" }, ms, if e < 0 { '-' } else { '+' }, e.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_ccx_rows() {
        let mut s = String::new();
        displacement_block(
            &mut s,
            "Nall",
            1.0,
            &[
                (1, [0.0, 0.0, 0.0], false),
                (2, [-9.138602e-3, -8.293981e-3, 2.509139e-1], false),
                (5, [5e-2, -2.417766e-3, -3.228451e-3], true),
            ],
        );
        let want = "\n displacements (vx,vy,vz) for set NALL and time  0.1000000E+01\n\n         1  0.000000E+00  0.000000E+00  0.000000E+00\n         2 -9.138602E-03 -8.293981E-03  2.509139E-01\n         5  5.000000E-02 -2.417766E-03 -3.228451E-03 L\n";
        assert_eq!(s, want);
        // RF with TOTALS=YES, as ccx 2.20 printed it for a clamped two-element S4 strip
        let mut s = String::new();
        force_block(
            &mut s,
            "LEFT",
            1.0,
            &[(1, [-2.385920e2, 4.031912, -1.399394e1], false), (4, [-1.218653e2, 5.690076e1, -1.264030e1], false)],
        );
        force_total(&mut s, "LEFT", 1.0, [-3.604573e2, 6.093267e1, -2.663425e1]);
        let want = "\n forces (fx,fy,fz) for set LEFT and time  0.1000000E+01\n\n         1 -2.385920E+02  4.031912E+00 -1.399394E+01\n         4 -1.218653E+02  5.690076E+01 -1.264030E+01\n\n total force (fx,fy,fz) for set LEFT and time  0.1000000E+01\n\n       -3.604573E+02  6.093267E+01 -2.663425E+01\n";
        assert_eq!(s, want);
        assert_eq!(fortran_e(1e-100), " 1.000000-100");
        assert_eq!(fortran_e14(2.0), " 0.2000000E+01");
    }
}
