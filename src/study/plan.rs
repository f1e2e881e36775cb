//! A study's axes, their product (the runs) and the runs' names.

use crate::overrides::Set;

/// One axis: a config key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: Vec<toml::Value>,
}

/// One run of the product: its number, its name and its axis values (in axis order).
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub index: usize,
    pub name: String,
    pub values: Vec<Set>,
}

/// The axes of an `[axes]` table: each key whose value is an array (dotted keys quoted,
/// `"material.k_bend" = [...]`, or as nested tables, `material.k_bend = [...]`), in the order of
/// the file.
pub fn axes_of(table: &toml::Table) -> Result<Vec<Axis>, String> {
    let mut leaves = Vec::new();
    crate::overrides::flatten("", table, &mut leaves);
    let mut axes = Vec::new();
    for (key, v) in leaves {
        let toml::Value::Array(values) = v else {
            return Err(format!(
                "axes.{key} = {}: an axis is an array of the values to run, e.g. [1000.0, 100.0]",
                crate::overrides::shown(&v)
            ));
        };
        if values.is_empty() {
            return Err(format!("axes.{key} = []: give at least one value"));
        }
        for (i, a) in values.iter().enumerate() {
            if values[..i].contains(a) {
                return Err(format!(
                    "axes.{key}: the value {} is there twice",
                    crate::overrides::shown(a)
                ));
            }
        }
        axes.push(Axis { key, values });
    }
    Ok(axes)
}

/// A value in a directory name: numbers as short as they round-trip (1000.0 is `1000`),
/// strings bare; characters other than letters, digits and `.+-_` as `_`.
pub fn value_label(v: &toml::Value) -> String {
    let raw = match v {
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    raw.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '+' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The name of each axis in run names: the key's last part (`k_bend`), or the whole key when two
/// axes share their last part.
pub fn axis_labels(axes: &[Axis]) -> Vec<String> {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    axes.iter()
        .map(|a| {
            let l = last(&a.key);
            if axes.iter().filter(|b| last(&b.key) == l).count() > 1 {
                a.key.clone()
            } else {
                l
            }
        })
        .collect()
}

/// The product of the axes, the first axis varying slowest; with no axes, one run `base`.
pub fn product(axes: &[Axis]) -> Vec<Point> {
    let labels = axis_labels(axes);
    let n: usize = axes.iter().map(|a| a.values.len()).product();
    (0..n)
        .map(|index| {
            let mut rest = index;
            let mut picks = vec![0; axes.len()];
            for (k, a) in axes.iter().enumerate().rev() {
                picks[k] = rest % a.values.len();
                rest /= a.values.len();
            }
            let values: Vec<Set> = axes
                .iter()
                .zip(&picks)
                .map(|(a, &i)| Set {
                    key: a.key.clone(),
                    value: a.values[i].clone(),
                })
                .collect();
            let name = if axes.is_empty() {
                "base".to_string()
            } else {
                labels
                    .iter()
                    .zip(&values)
                    .map(|(l, s)| format!("{l}={}", value_label(&s.value)))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            Point {
                index,
                name,
                values,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_is_ordered_and_named_by_its_values() {
        let t: toml::Table = r#"
            "material.k_bend" = [1000.0, 100.0]
            material.plastic = [false, true]
            "dynamics.seed" = [1, 2, 3]
        "#
        .parse()
        .unwrap();
        let axes = axes_of(&t).unwrap();
        assert_eq!(axes.len(), 3);
        let p = product(&axes);
        assert_eq!(p.len(), 12);
        assert_eq!(p[0].name, "k_bend=1000,plastic=false,seed=1");
        assert_eq!(p[1].name, "k_bend=1000,plastic=false,seed=2");
        assert_eq!(p[11].name, "k_bend=100,plastic=true,seed=3");
        let names: std::collections::HashSet<_> = p.iter().map(|q| &q.name).collect();
        assert_eq!(names.len(), 12);
        assert_eq!(value_label(&toml::Value::Float(0.1)), "0.1");
        let twice: toml::Table = "\"wall.sigma\" = [0.4]\n\"self_avoidance.sigma\" = [0.9]"
            .parse()
            .unwrap();
        assert_eq!(
            product(&axes_of(&twice).unwrap())[0].name,
            "wall.sigma=0.4,self_avoidance.sigma=0.9"
        );
        let bad: toml::Table = "\"wall.speed\" = 0.1".parse().unwrap();
        assert!(axes_of(&bad).unwrap_err().contains("array"));
    }
}
