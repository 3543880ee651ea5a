//! Symbol addresses from a 32-bit little-endian ELF image (the firmware),
//! so that the tests can find a static or a linker symbol by name rather
//! than by an address that moves with every build.

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};

/// The symbol table of an image: `(name, value, size)` for every symbol.
pub struct Symbols(Vec<(String, u32, u32)>);

impl Symbols {
    /// Reads the symbol table of the ELF file at `path`.
    pub fn read(path: &Path) -> Result<Self> {
        let image = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(&image).with_context(|| format!("parsing the ELF image {}", path.display()))
    }

    /// Parses the symbol table of an ELF32 little-endian image.
    pub fn parse(image: &[u8]) -> Result<Self> {
        ensure!(
            image.get(..4) == Some(b"\x7fELF".as_slice()),
            "not an ELF file"
        );
        ensure!(image.get(4) == Some(&1), "not a 32-bit ELF file");
        ensure!(image.get(5) == Some(&1), "not a little-endian ELF file");
        let shoff = u32_at(image, 0x20)? as usize;
        let shentsize = u16_at(image, 0x2E)? as usize;
        let shnum = u16_at(image, 0x30)? as usize;
        let section = |i: usize| -> Result<(u32, usize, usize, usize)> {
            let at = shoff + i * shentsize;
            Ok((
                u32_at(image, at + 4)?,           // sh_type
                u32_at(image, at + 16)? as usize, // sh_offset
                u32_at(image, at + 20)? as usize, // sh_size
                u32_at(image, at + 24)? as usize, // sh_link
            ))
        };
        const SHT_SYMTAB: u32 = 2;
        let Some((_, offset, size, link)) = (0..shnum)
            .map(section)
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .find(|s| s.0 == SHT_SYMTAB)
        else {
            bail!("no symbol table (a stripped image?)");
        };
        let (_, str_offset, str_size, _) = section(link)?;
        let strings = image
            .get(str_offset..str_offset + str_size)
            .context("string table out of the file")?;
        let mut symbols = Vec::new();
        for at in (offset..offset + size).step_by(16) {
            let name_at = u32_at(image, at)? as usize;
            let value = u32_at(image, at + 4)?;
            let size = u32_at(image, at + 8)?;
            let name = strings
                .get(name_at..)
                .context("symbol name out of the table")?;
            let end = name.iter().position(|&b| b == 0).unwrap_or(name.len());
            symbols.push((
                String::from_utf8_lossy(&name[..end]).into_owned(),
                value,
                size,
            ));
        }
        Ok(Symbols(symbols))
    }

    /// The value (address) of the symbol `name`.
    pub fn address(&self, name: &str) -> Result<u32> {
        self.0
            .iter()
            .find(|(n, ..)| n == name)
            .map(|&(_, value, _)| value)
            .with_context(|| format!("no symbol {name} in the image"))
    }

    /// The value of the one symbol whose name contains `part`: for a
    /// static, whose mangled name holds its path (`4uart9RX_ERRORS`) and a
    /// hash that changes with the build.
    pub fn address_containing(&self, part: &str) -> Result<u32> {
        Ok(self.span_containing(part)?.0)
    }

    /// The value and size of the one symbol whose name contains `part`
    /// (for a function: its address, with the Thumb bit, and its length).
    pub fn span_containing(&self, part: &str) -> Result<(u32, u32)> {
        let mut found = self.0.iter().filter(|(n, ..)| n.contains(part));
        let Some(&(_, value, size)) = found.next() else {
            bail!("no symbol containing {part} in the image");
        };
        if found.any(|&(_, v, _)| v != value) {
            bail!("several symbols contain {part}");
        }
        Ok((value, size))
    }
}

fn u32_at(image: &[u8], at: usize) -> Result<u32> {
    let bytes = image.get(at..at + 4).context("ELF file truncated")?;
    Ok(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]))
}

fn u16_at(image: &[u8], at: usize) -> Result<u16> {
    let bytes = image.get(at..at + 2).context("ELF file truncated")?;
    Ok(u16::from_le_bytes([bytes[0], bytes[1]]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_an_elf_file_is_refused() {
        assert!(Symbols::parse(b"not an image").is_err());
        assert!(Symbols::parse(b"").is_err());
    }
}
