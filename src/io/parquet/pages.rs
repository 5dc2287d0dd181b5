//! Column readers whose pages are checked before the `parquet` crate's decoder sees them.
//!
//! The crate's Arrow reader builder reads each column chunk through a `SerializedPageReader`
//! and hands every page straight to its value decoder, which trusts the page headers: a data
//! page that says `PLAIN_DICTIONARY` or `RLE_DICTIONARY` in a chunk whose dictionary page
//! never came panics there ("Decoder for dict should have been set",
//! `ColumnValueDecoderImpl::set_data` in parquet 60.2's `column/reader/decoder.rs`; found by
//! fuzzing: `fuzz/regressions/parquet-dictionary-page-missing.parquet`).
//!
//! So the readers here are built the way the builder builds them (the same page reader, the
//! same field levels, through the crate's public `RowGroups` seam), with one difference:
//! each page reader is wrapped in [`CheckedPages`], which looks at every page header as the
//! page comes out of the page reader and refuses one the decoder would panic on, naming the
//! row group, the column and the page. The pages are the ones the decoder reads next, so the
//! check costs a comparison per page: no extra read, no second decompression or decoding.

use crate::{Error, ErrorKind, Result};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{ArrowReaderMetadata, ParquetRecordBatchReader, RowGroups};
use parquet::arrow::parquet_to_arrow_field_levels;
use parquet::basic::Encoding;
use parquet::column::page::{Page, PageIterator, PageMetadata, PageReader};
use parquet::errors::ParquetError;
use parquet::file::metadata::{ParquetMetaData, RowGroupMetaData};
use parquet::file::serialized_reader::SerializedPageReader;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

/// A reader of the root columns `roots` of the row groups `groups` (every group when `None`)
/// of the file at `path`, in batches of `batch` rows, every page checked by [`CheckedPages`].
pub(crate) fn checked_reader(
    path: &Path,
    meta: &ArrowReaderMetadata,
    roots: impl IntoIterator<Item = usize>,
    groups: Option<Vec<usize>>,
    batch: usize,
) -> Result<ParquetRecordBatchReader> {
    let file = File::open(path).map_err(|e| Error::io("opening", e))?;
    let md = Arc::clone(meta.metadata());
    let groups = groups.unwrap_or_else(|| (0..md.num_row_groups()).collect());
    if let Some(&g) = groups.iter().find(|&&g| g >= md.num_row_groups()) {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("row group {g} of a file with {}", md.num_row_groups()),
        ));
    }
    let mask = ProjectionMask::roots(meta.parquet_schema(), roots);
    // The builder resolves the Arrow types with the file's embedded schema as the hint; the
    // metadata's schema is that resolution, so it gives the same types again.
    let levels =
        parquet_to_arrow_field_levels(meta.parquet_schema(), mask, Some(meta.schema().fields()))
            .map_err(super::parquet_error)?;
    // The builder caps the batch at the file's row count to avoid a large buffer; so do we.
    let rows: usize = groups.iter().map(|&g| row_count(md.row_group(g))).sum();
    let batch = batch.min(rows).max(1);
    let chunks = Chunks { file: Arc::new(file), md, groups };
    ParquetRecordBatchReader::try_new_with_row_groups(&levels, &chunks, batch, None)
        .map_err(super::parquet_error)
}

/// A row group's row count (checked non-negative with the footer, `check_extents`).
fn row_count(g: &RowGroupMetaData) -> usize {
    usize::try_from(g.num_rows()).unwrap_or(0)
}

/// The chosen row groups of one file, as the crate's reader asks for them.
struct Chunks {
    file: Arc<File>,
    md: Arc<ParquetMetaData>,
    groups: Vec<usize>,
}

impl RowGroups for Chunks {
    fn num_rows(&self) -> usize {
        self.groups.iter().map(|&g| row_count(self.md.row_group(g))).sum()
    }

    fn column_chunks(&self, leaf: usize) -> parquet::errors::Result<Box<dyn PageIterator>> {
        Ok(Box::new(ChunkPages {
            file: Arc::clone(&self.file),
            md: Arc::clone(&self.md),
            leaf,
            groups: self.groups.clone().into_iter(),
        }))
    }

    fn row_groups(&self) -> Box<dyn Iterator<Item = &RowGroupMetaData> + '_> {
        Box::new(self.groups.iter().map(|&g| self.md.row_group(g)))
    }

    fn metadata(&self) -> &ParquetMetaData {
        &self.md
    }
}

/// One leaf column's chunks, row group after row group, each as a checked page reader.
struct ChunkPages {
    file: Arc<File>,
    md: Arc<ParquetMetaData>,
    leaf: usize,
    groups: std::vec::IntoIter<usize>,
}

impl Iterator for ChunkPages {
    type Item = parquet::errors::Result<Box<dyn PageReader>>;

    fn next(&mut self) -> Option<Self::Item> {
        let g = self.groups.next()?;
        let rg = self.md.row_group(g);
        let chunk = rg.column(self.leaf);
        // As the crate's own page iterator does (`ReaderPageIterator::next_page_reader`):
        // the offset index's page locations when the footer's page index was loaded.
        let locations = self.md.page_index().and_then(|i| i.page_locations(g, self.leaf).cloned());
        let r = SerializedPageReader::new(Arc::clone(&self.file), chunk, row_count(rg), locations);
        Some(r.map(|inner| {
            Box::new(CheckedPages {
                inner,
                group: g,
                column: chunk.column_path().string(),
                data_pages: 0,
                dictionary: false,
            }) as Box<dyn PageReader>
        }))
    }
}

impl PageIterator for ChunkPages {}

/// A page reader that refuses, before the decoder sees it, a page the decoder would panic on.
struct CheckedPages {
    inner: SerializedPageReader<File>,
    group: usize,
    column: String,
    /// Data pages handed out so far, for errors naming the page.
    data_pages: usize,
    /// Whether a dictionary page has been handed out.
    dictionary: bool,
}

impl CheckedPages {
    fn check(&mut self, p: &Page) -> parquet::errors::Result<()> {
        let encoding = match p {
            Page::DataPage { encoding, .. } | Page::DataPageV2 { encoding, .. } => encoding,
            Page::DictionaryPage { .. } => {
                self.dictionary = true;
                return Ok(());
            }
        };
        let n = self.data_pages;
        self.data_pages += 1;
        if matches!(encoding, Encoding::PLAIN_DICTIONARY | Encoding::RLE_DICTIONARY)
            && !self.dictionary
        {
            return Err(ParquetError::General(format!(
                "row group {}, column `{}`, data page {n} (counting from 0): encoded {encoding}, \
                 but no dictionary page comes before it in the column chunk",
                self.group, self.column
            )));
        }
        Ok(())
    }
}

impl Iterator for CheckedPages {
    type Item = parquet::errors::Result<Page>;

    fn next(&mut self) -> Option<Self::Item> {
        self.get_next_page().transpose()
    }
}

impl PageReader for CheckedPages {
    fn get_next_page(&mut self) -> parquet::errors::Result<Option<Page>> {
        let p = self.inner.get_next_page()?;
        if let Some(p) = &p {
            self.check(p)?;
        }
        Ok(p)
    }

    fn peek_next_page(&mut self) -> parquet::errors::Result<Option<PageMetadata>> {
        self.inner.peek_next_page()
    }

    fn skip_next_page(&mut self) -> parquet::errors::Result<()> {
        self.inner.skip_next_page()
    }

    fn supports_deferred_dictionary(&self) -> bool {
        self.inner.supports_deferred_dictionary()
    }

    fn take_deferred_dictionary(&mut self) -> parquet::errors::Result<Option<Page>> {
        let p = self.inner.take_deferred_dictionary()?;
        if matches!(p, Some(Page::DictionaryPage { .. })) {
            self.dictionary = true;
        }
        Ok(p)
    }

    fn at_record_boundary(&mut self) -> parquet::errors::Result<bool> {
        self.inner.at_record_boundary()
    }
}
