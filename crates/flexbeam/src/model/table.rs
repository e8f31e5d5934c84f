//! `profile = "table"`: a measured or designed motion read from a CSV file and turned into
//! splines. Columns (by header name, any order): `t` (s, from 0, strictly increasing), then
//! `angle_deg` (deg) or `omega` (rad/s), one of them, and optionally `x` and `y` together (the
//! inertial position of the hub point A*, m). And a hub body's torque (`profile = "torque"`
//! with `file`): columns `t` and `torque` (N m).

use std::path::Path;
use std::sync::Arc;

use super::motion::{HubTranslation, Spin, SpinTable};
use super::spline::{CubicSpline, MIN_SAMPLES};

/// The motion a table describes.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionTable {
    pub spin: Spin,
    pub translation: Option<HubTranslation>,
    /// The last sample time, s: runs may not go beyond it.
    pub t_last: f64,
}

/// Reads and checks the table at `path`; the error is a sentence that names the file (and the
/// row and column of a bad cell).
pub fn read(path: &Path) -> Result<MotionTable, String> {
    let shown = path.display();
    let (headers, t, data) = read_samples(path, |headers, column| {
        let spin_col = match (column("angle_deg"), column("omega")) {
            (Some(c), None) | (None, Some(c)) => c,
            (Some(_), Some(_)) => {
                return Err(format!("{shown}: give either a column \"angle_deg\" or \"omega\", not both"))
            }
            (None, None) => {
                return Err(format!(
                    "{shown}: needs a column \"angle_deg\" (deg) or \"omega\" (rad/s); its header is {headers:?}"
                ))
            }
        };
        let hub_cols = match (column("x"), column("y")) {
            (Some(x), Some(y)) => Some([x, y]),
            (None, None) => None,
            _ => return Err(format!("{shown}: the hub position needs both columns \"x\" and \"y\" (m)")),
        };
        Ok([spin_col].into_iter().chain(hub_cols.into_iter().flatten()).collect())
    })?;
    let spline = |values: &[f64]| CubicSpline::new(t.clone(), values.to_vec());
    let spin = if headers[0] == "angle_deg" {
        SpinTable::Angle(spline(&data[0].iter().map(|d| d.to_radians()).collect::<Vec<_>>()))
    } else {
        SpinTable::Rate(spline(&data[0]))
    };
    let translation = (data.len() == 3).then(|| HubTranslation::Table(Arc::new([spline(&data[1]), spline(&data[2])])));
    Ok(MotionTable { spin: Spin::Table(Arc::new(spin)), translation, t_last: t[t.len() - 1] })
}

/// A hub body's drive as a table (`profile = "torque"` with `file`): columns `t` (s) and
/// `torque` (N m), and for a free hub optionally `force_x`, `force_y` (N, on its centre,
/// inertial axes: the hub's at t = 0), splined.
#[derive(Clone, Debug)]
pub struct TorqueTable {
    pub torque: CubicSpline,
    pub force: Option<[CubicSpline; 2]>,
    /// The last sample time, s.
    pub t_last: f64,
}

pub fn read_torque(path: &Path) -> Result<TorqueTable, String> {
    let shown = path.display();
    let (names, t, data) = read_samples(path, |headers, column| {
        let Some(torque) = column("torque") else {
            return Err(format!("{shown}: needs a column \"torque\" (N m); its header is {headers:?}"));
        };
        match (column("force_x"), column("force_y")) {
            (Some(x), Some(y)) => Ok(vec![torque, x, y]),
            (None, None) => Ok(vec![torque]),
            (Some(_), None) | (None, Some(_)) => {
                Err(format!("{shown}: give both force_x and force_y (N), or neither; its header is {headers:?}"))
            }
        }
    })?;
    let t_last = t[t.len() - 1];
    let spline = |k: usize| CubicSpline::new(t.clone(), data[k].clone());
    let force = (names.len() == 3).then(|| [spline(1), spline(2)]);
    Ok(TorqueTable { torque: spline(0), force, t_last })
}

/// The samples of a table: the column `t` (checked: from 0, strictly increasing, enough for a
/// spline) and the columns `wanted` picks from the header (it gets the header and a lookup by
/// name), with the picked columns' names.
#[allow(clippy::type_complexity)]
fn read_samples(
    path: &Path,
    wanted: impl Fn(&[String], &dyn Fn(&str) -> Option<usize>) -> Result<Vec<usize>, String>,
) -> Result<(Vec<String>, Vec<f64>, Vec<Vec<f64>>), String> {
    let shown = path.display();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| format!("cannot read {shown}: {}", reason(&e)))?;
    let headers: Vec<String> =
        reader.headers().map_err(|e| format!("{shown}: {}", reason(&e)))?.iter().map(str::to_owned).collect();
    let column = |name: &str| headers.iter().position(|h| h == name);
    let Some(t_col) = column("t") else {
        return Err(format!("{shown}: needs a column \"t\" (s); its header is {headers:?}"));
    };
    let picked = wanted(&headers, &column)?;
    let columns: Vec<usize> = std::iter::once(t_col).chain(picked.iter().copied()).collect();
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    for (r, record) in reader.records().enumerate() {
        // Row numbers as a spreadsheet shows them: the header is row 1.
        let row = r + 2;
        let record = record.map_err(|e| format!("{shown}: row {row}: {}", reason(&e)))?;
        for (values, &c) in data.iter_mut().zip(&columns) {
            let cell = record.get(c).unwrap_or("");
            let value = cell.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                format!("{shown}: row {row}, column {:?}: expected a finite number, got {cell:?}", headers[c])
            })?;
            values.push(value);
        }
    }
    let t = data.remove(0);
    if t.len() < MIN_SAMPLES {
        return Err(format!("{shown}: has {} rows of samples; a spline needs at least {MIN_SAMPLES}", t.len()));
    }
    if t[0] != 0.0 {
        return Err(format!("{shown}: column \"t\" must start at 0 s (the start of the run), got {}", t[0]));
    }
    if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "{shown}: column \"t\" must increase strictly: row {} has t = {} after {}",
            k + 3,
            t[k + 1],
            t[k]
        ));
    }
    Ok((picked.iter().map(|&c| headers[c].clone()).collect(), t, data))
}

/// A CSV error in words, without the crate's position prefix where the message has one.
fn reason(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("has {len} cells where the header has {expected_len}")
        }
        _ => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Result<MotionTable, String> {
        let dir = std::env::temp_dir().join(format!("flexbeam-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("t{}.csv", text.len()));
        std::fs::write(&path, text).unwrap();
        let result = read(&path);
        std::fs::remove_file(&path).ok();
        result
    }

    #[test]
    fn reads_angle_rate_and_hub_columns() {
        let t = table("t,angle_deg,x,y\n0,0,1,2\n1,10,1,2\n2,20,1,2\n3,30,1,2\n").unwrap();
        assert_eq!(t.t_last, 3.0);
        assert!((t.spin.rate(1.5) - 10f64.to_radians()).abs() < 1e-12);
        assert!((t.spin.angle(1.5) - 15f64.to_radians()).abs() < 1e-12);
        // The hub stands still: its position is the origin of the motion.
        assert_eq!(t.translation.unwrap().position(2.5), [0.0, 0.0]);
        let w = table("omega, t\n1,0\n1,1\n1,2\n1,3\n").unwrap();
        assert!((w.spin.angle(2.0) - 2.0).abs() < 1e-12 && w.translation.is_none());
    }

    /// A torque table: its spline through the samples, its last time, and a missing column named.
    #[test]
    fn reads_a_torque_table() {
        let dir = std::env::temp_dir().join(format!("flexbeam-torque-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("torque.csv");
        std::fs::write(&path, "t,torque\n0,0\n1,10\n2,20\n3,30\n").unwrap();
        let table = read_torque(&path).unwrap();
        assert!((table.torque.value(1.5) - 15.0).abs() < 1e-12 && table.t_last == 3.0 && table.force.is_none());
        std::fs::write(&path, "t,tau\n0,0\n1,10\n2,20\n3,30\n").unwrap();
        assert!(read_torque(&path).unwrap_err().contains("needs a column \"torque\""));
        std::fs::write(&path, "t,torque,force_y,force_x\n0,0,1,0\n1,10,1,2\n2,20,1,4\n3,30,1,6\n").unwrap();
        let force = read_torque(&path).unwrap().force.unwrap();
        assert!((force[0].value(1.5) - 3.0).abs() < 1e-12 && (force[1].value(2.5) - 1.0).abs() < 1e-12);
        std::fs::write(&path, "t,torque,force_x\n0,0,1\n1,10,1\n2,20,1\n3,30,1\n").unwrap();
        assert!(read_torque(&path).unwrap_err().contains("both force_x and force_y"));
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn refuses_bad_tables_with_the_reason() {
        let cases = [
            ("t,omega\n0,1\n1,1\n2,1\n", "at least 4"),
            ("t,omega\n0.5,1\n1,1\n2,1\n3,1\n", "must start at 0"),
            ("t,omega\n0,1\n1,1\n1,1\n3,1\n", "row 4 has t = 1 after 1"),
            ("t,omega,angle_deg\n0,1,0\n1,1,0\n2,1,0\n3,1,0\n", "not both"),
            ("t,x,y\n0,1,0\n1,1,0\n2,1,0\n3,1,0\n", "\"angle_deg\" (deg) or \"omega\""),
            ("t,omega\n0,1\n1,nan\n2,1\n3,1\n", "row 3, column \"omega\": expected a finite number, got \"nan\""),
            ("t,omega,x\n0,1,0\n1,1,0\n2,1,0\n3,1,0\n", "both columns \"x\" and \"y\""),
            ("time,omega\n0,1\n1,1\n2,1\n3,1\n", "needs a column \"t\""),
            ("t,omega\n0,1\n1\n2,1\n3,1\n", "row 3: has 1 cells where the header has 2"),
        ];
        for (text, expected) in cases {
            let error = table(text).unwrap_err();
            assert!(error.contains(expected), "{text:?}: {error}");
        }
        let missing = read(Path::new("/nonexistent/slew.csv")).unwrap_err();
        // The reason is the operating system's, as `std::fs` gives it.
        let os = std::fs::File::open("/nonexistent/slew.csv").unwrap_err().to_string();
        assert_eq!(missing, format!("cannot read /nonexistent/slew.csv: {os}"));
    }
}
