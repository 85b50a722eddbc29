//! Every user's score vector σ, read from score_vectors.parquet.

use crate::ResearchError;
use arrow_array::Float64Array;
use arrow_schema::{DataType, Field};
use parquet_out::field;
use release_reader::read::Release;
use release_reader::scan::{column, WholeTable};
use schema::error::Location;
use schema::tables::{ITEM_ID, POSITION, SIGMA, USER_ID};
use schema::Table;
use std::collections::{BTreeMap, HashMap};

/// Every user's σ: the item ids in σ order, and each user's values in that order.
pub struct Sigma {
    pub items: Vec<String>,
    pub by_user: HashMap<String, Vec<Option<f64>>>,
}

impl Sigma {
    pub fn read(release: &Release) -> Result<Sigma, ResearchError> {
        let source = release.checked_path(Table::ScoreVectors)?;
        let table = WholeTable::read(&source)?;
        let (ids, items) = (table.strings(USER_ID)?, table.strings(ITEM_ID)?);
        let positions = table.u32s(POSITION)?;
        let sigma: Vec<f64> = table
            .batches
            .iter()
            .map(|b| column::<Float64Array>(&source, b, SIGMA).map(|c| c.values().to_vec()))
            .collect::<Result<Vec<_>, _>>()?
            .concat();
        let mut order: BTreeMap<u32, String> = BTreeMap::new();
        let mut values: HashMap<&str, BTreeMap<u32, f64>> = HashMap::new();
        for k in 0..ids.len() {
            let p = positions[k].ok_or_else(|| {
                let cell = Location::cell(k as u64 + 1, POSITION);
                ResearchError::invalid(&source, cell, "null: every σ entry has its position")
            })?;
            order.insert(p, items[k].clone());
            values.entry(&ids[k]).or_default().insert(p, sigma[k]);
        }
        let by_user = values
            .into_iter()
            .map(|(user, v)| {
                let row = order.keys().map(|p| v.get(p).copied()).collect();
                (user.to_string(), row)
            })
            .collect();
        Ok(Sigma {
            items: order.into_values().collect(),
            by_user,
        })
    }

    /// The σ fields, in σ order.
    pub fn fields(&self) -> Vec<Field> {
        self.items
            .iter()
            .map(|item| {
                field(
                    &format!("sigma_{item}"),
                    DataType::Float64,
                    true,
                    "",
                    &format!(
                        "σ of item {item}: the policy rater's score over the item's maximum, in [0, 1]"
                    ),
                )
            })
            .collect()
    }

    pub fn of(&self, user_id: &str, k: usize) -> Option<f64> {
        self.by_user.get(user_id).and_then(|v| v[k])
    }
}
