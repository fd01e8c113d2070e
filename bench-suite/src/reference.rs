//! Reference tables: the files in `bench-suite/data/`, copied from `shared/reference` with
//! their source line, compiled in with `include_str!`.

use anyhow::{bail, Result};

/// Martin & Moyce (1952) Table 2: surge front (T, Z) for a column of height 2a.
pub const MARTIN_MOYCE: &str = include_str!("../data/martin_moyce_front_n2_a2.25.csv");
/// Koshizuka & Oka (1996) MPS surge front (T, Z) for the same column of height 2a.
pub const KOSHIZUKA_OKA_MPS: &str = include_str!("../data/koshizuka_oka_1996_mps_front_n2.csv");
/// Monaghan (1994) elliptical drop: RK4 solution of the semi-axis ODE (t, a, b, A, p_centre).
pub const ELLIPTIC_DROP_ODE: &str = include_str!("../data/elliptical_drop_monaghan1994_ode.csv");

/// Ghia, Ghia & Shin (1982) Table I, re = 100: u on the vertical centreline (j, y, u).
pub const GHIA_RE100_U: &str = include_str!("../data/ghia_re100_u.csv");
/// Ghia et al. (1982) Table II, re = 100: v on the horizontal centreline (i, x, v).
pub const GHIA_RE100_V: &str = include_str!("../data/ghia_re100_v.csv");
/// Ghia et al. (1982) Table I, re = 1000.
pub const GHIA_RE1000_U: &str = include_str!("../data/ghia_re1000_u.csv");
/// Ghia et al. (1982) Table II, re = 1000.
pub const GHIA_RE1000_V: &str = include_str!("../data/ghia_re1000_v.csv");
/// Buchner (2002) wall pressure of the Colagrossi & Landrini dam break, (t sqrt(g/H), p/(rho g H)).
pub const BUCHNER: &str = include_str!("../data/buchner2002_pressure_colagrossi_db_pysph.csv");

/// Kleefsman et al. (2005), SPHERIC benchmark test 2 (MARIN): pressures P1, P3 on the
/// obstacle's front face and water heights at x = 0.992 and 2.638 m (t, p_P1, p_P3, h_x0992,
/// h_x2638), about 1 kHz.
pub const KLEEFSMAN: &str = include_str!("../data/kleefsman2005_spheric2.csv");

/// The 3D Taylor-Green vortex at Re = 1600, spectral DNS on 512^3 (t, K, eps, enstrophy).
pub const TGV3D_SPECTRAL: &str = include_str!("../data/tgv3d_re1600_spectral_512.csv");

/// A numeric table: its column headers and its rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column headers (the first line that is not a `#` comment).
    pub headers: Vec<String>,
    /// Rows of numbers, each as long as `headers`.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Parses CSV text: `#` lines are comments, the first other line holds the headers, the
    /// rest numbers. The error names the line.
    pub fn parse(text: &str) -> Result<Self> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((_, head)) = lines.next() else {
            bail!("reference table without a header line")
        };
        let headers = split_csv(head).map(str::to_string).collect::<Vec<_>>();
        let mut rows = Vec::new();
        for (n, line) in lines {
            let row = split_csv(line)
                .map(str::parse::<f64>)
                .collect::<Result<Vec<_>, _>>();
            match row {
                Ok(r) if r.len() == headers.len() => rows.push(r),
                Ok(r) => bail!(
                    "line {}: {} values for {} columns",
                    n + 1,
                    r.len(),
                    headers.len()
                ),
                Err(e) => bail!("line {}: {e}: '{line}'", n + 1),
            }
        }
        Ok(Self { headers, rows })
    }

    /// Column `k` of every row.
    pub fn column(&self, k: usize) -> Vec<f64> {
        self.rows.iter().map(|r| r[k]).collect()
    }
}

/// Splits one CSV line whose fields hold no quoted commas. Header fields such as
/// `t(s)` or `a(-; x semi-axis / R)` contain no comma, so plain splitting suffices.
fn split_csv(line: &str) -> impl Iterator<Item = &str> {
    line.split(',').map(str::trim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_load_with_expected_rows() {
        let mm = Table::parse(MARTIN_MOYCE).unwrap();
        assert_eq!(mm.headers.len(), 2);
        assert_eq!(mm.rows.len(), 16);
        assert_eq!(mm.rows[0], vec![0.0, 1.0]);
        assert_eq!(mm.rows[15], vec![3.33, 4.11]);
        let t = mm.column(0);
        assert!(t.windows(2).all(|w| w[1] > w[0]), "T increasing");
        let mps = Table::parse(KOSHIZUKA_OKA_MPS).unwrap();
        assert_eq!((mps.headers.len(), mps.rows.len()), (2, 18));
        assert_eq!(mps.rows[0], vec![0.0, 1.002]);
        assert_eq!(mps.rows[17], vec![2.943, 3.997]);
        assert!(
            mps.column(0).windows(2).all(|w| w[1] > w[0]),
            "T increasing"
        );
        let drop = Table::parse(ELLIPTIC_DROP_ODE).unwrap();
        assert_eq!(drop.headers.len(), 5);
        assert_eq!(drop.rows.len(), 39);
        assert_eq!(drop.rows[38][0], 0.0076);
        for g in [GHIA_RE100_U, GHIA_RE100_V, GHIA_RE1000_U, GHIA_RE1000_V] {
            let t = Table::parse(g).unwrap();
            assert_eq!((t.headers.len(), t.rows.len()), (3, 17));
        }
        let b = Table::parse(BUCHNER).unwrap();
        assert_eq!(b.headers.len(), 2);
        assert!(b.rows.len() > 80 && b.rows.iter().all(|r| r[0] >= 0.0 && r[0] < 8.0));
        assert!(Table::parse("# c\nx,y\n1,2\n3\n")
            .unwrap_err()
            .to_string()
            .contains("line 4"));
    }
}
