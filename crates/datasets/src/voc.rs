//! PASCAL VOC: `Annotations/*.xml`, `SegmentationClass/*.png` (palette
//! PNGs: 0 background, 7 car, 255 void), `ImageSets` lists; and the writers
//! of the same files.

use std::path::Path;

use image::RgbImage;

use crate::error::{format, read, Error, Result};

/// VOC's class index of `car`.
pub const CAR: u8 = 7;
/// VOC's "void" label (object boundaries, ignored regions).
pub const VOID: u8 = 255;

/// One `<object>` of a VOC annotation.
#[derive(Clone, Debug, PartialEq)]
pub struct VocObject {
    /// Class name (`car`, …).
    pub name: String,
    /// The `<pose>` text (`Left`, `Unspecified`, …).
    pub pose: String,
    /// Truncated by the image border.
    pub truncated: bool,
    /// Occluded (VOC 2010+).
    pub occluded: bool,
    /// Marked difficult.
    pub difficult: bool,
    /// `[xmin, ymin, xmax, ymax]`, 1-based inclusive, as in the file.
    pub bbox: [f64; 4],
}

/// A VOC annotation file.
#[derive(Clone, Debug, PartialEq)]
pub struct VocAnnotation {
    /// `<filename>`.
    pub filename: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// `<segmented>`.
    pub segmented: bool,
    /// The objects.
    pub objects: Vec<VocObject>,
}

/// An element of an annotation: its name, its text (the trimmed text
/// pieces directly inside it, joined by a space) and its child elements;
/// attributes, comments and declarations are not kept.
#[derive(Clone, Debug, PartialEq, Default)]
pub(crate) struct Node {
    pub(crate) name: String,
    pub(crate) text: String,
    pub(crate) children: Vec<Node>,
}

impl Node {
    fn child(&self, name: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.name == name)
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The deepest element nesting an annotation may have (VOC's is 3).
const MAX_DEPTH: usize = 64;

/// Parses an annotation's XML (with `roxmltree`) into its element tree.
///
/// # Errors
/// The parser's message (with line and column) for malformed XML, or a
/// nesting deeper than [`MAX_DEPTH`].
pub(crate) fn parse_xml(s: &str) -> std::result::Result<Node, String> {
    let doc = roxmltree::Document::parse(s).map_err(|e| e.to_string())?;
    fn convert(n: roxmltree::Node<'_, '_>, depth: usize) -> std::result::Result<Node, String> {
        let name = n.tag_name().name().to_string();
        if depth > MAX_DEPTH {
            let p = n.document().text_pos_at(n.range().start);
            return Err(format!("{p}: <{name}> is nested deeper than {MAX_DEPTH}"));
        }
        let mut node = Node { name, ..Node::default() };
        for c in n.children() {
            if c.is_element() {
                node.children.push(convert(c, depth + 1)?);
            } else if let Some(t) = c.text().filter(|_| c.is_text()) {
                let t = t.trim();
                if !t.is_empty() {
                    if !node.text.is_empty() {
                        node.text.push(' ');
                    }
                    node.text.push_str(t);
                }
            }
        }
        Ok(node)
    }
    convert(doc.root_element(), 1)
}

impl VocAnnotation {
    /// Parses an annotation's text (`path` names it in errors).
    ///
    /// # Errors
    /// [`Error::Format`] for malformed XML, a missing `<size>` or
    /// `<bndbox>` field, or a number that does not parse.
    pub fn parse(text: &str, path: &Path) -> Result<VocAnnotation> {
        let root = parse_xml(text).map_err(|m| format(path, m))?;
        if root.name != "annotation" {
            return Err(format(
                path,
                format!("root element <{}>, expected <annotation>", root.name),
            ));
        }
        let num = |n: Option<&Node>, what: &str| -> Result<f64> {
            let n = n.ok_or_else(|| format(path, format!("missing <{what}>")))?;
            n.text
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format(path, format!("<{what}> is {:?}, not a number", n.text)))
        };
        let flag = |n: &Node, what: &str| -> Result<bool> {
            match n.child(what) {
                None => Ok(false),
                Some(_) => Ok(num(n.child(what), what)? != 0.0),
            }
        };
        let size = root.child("size").ok_or_else(|| format(path, "missing <size>"))?;
        let mut objects = Vec::new();
        for o in root.children.iter().filter(|c| c.name == "object") {
            let bb =
                o.child("bndbox").ok_or_else(|| format(path, "an <object> without <bndbox>"))?;
            let bbox = [
                num(bb.child("xmin"), "xmin")?,
                num(bb.child("ymin"), "ymin")?,
                num(bb.child("xmax"), "xmax")?,
                num(bb.child("ymax"), "ymax")?,
            ];
            if bbox[0] > bbox[2] || bbox[1] > bbox[3] {
                return Err(format(path, format!("inverted box {bbox:?}")));
            }
            objects.push(VocObject {
                name: o
                    .child("name")
                    .map(|n| n.text.clone())
                    .ok_or_else(|| format(path, "an <object> without <name>"))?,
                pose: o.child("pose").map(|n| n.text.clone()).unwrap_or_default(),
                truncated: flag(o, "truncated")?,
                occluded: flag(o, "occluded")?,
                difficult: flag(o, "difficult")?,
                bbox,
            });
        }
        let dim = |what: &str| -> Result<u32> {
            let v = num(size.child(what), what)?;
            if v < 0.0 || v > u32::MAX as f64 || v.fract() != 0.0 {
                return Err(format(path, format!("<{what}> {v} is not a size")));
            }
            Ok(v as u32)
        };
        Ok(VocAnnotation {
            filename: root.child("filename").map(|n| n.text.clone()).unwrap_or_default(),
            width: dim("width")?,
            height: dim("height")?,
            segmented: flag(&root, "segmented")?,
            objects,
        })
    }

    /// Reads `path`.
    ///
    /// # Errors
    /// [`Error::Missing`] / [`Error::Io`], or those of [`VocAnnotation::parse`].
    pub fn read(path: &Path) -> Result<VocAnnotation> {
        let bytes = read(path, "VOC annotation")?;
        let text = String::from_utf8(bytes).map_err(|_| format(path, "not UTF-8"))?;
        VocAnnotation::parse(&text, path)
    }

    /// The XML text, in VOC's layout.
    pub fn to_xml(&self) -> String {
        let mut s = String::from("<annotation>\n");
        s += &format!(
            "\t<folder>VOC2011</folder>\n\t<filename>{}</filename>\n",
            escape(&self.filename)
        );
        s += &format!(
            "\t<size>\n\t\t<width>{}</width>\n\t\t<height>{}</height>\n\t\t<depth>3</depth>\n\t</size>\n",
            self.width, self.height
        );
        s += &format!("\t<segmented>{}</segmented>\n", u8::from(self.segmented));
        for o in &self.objects {
            s += &format!(
                "\t<object>\n\t\t<name>{}</name>\n\t\t<pose>{}</pose>\n\t\t<truncated>{}</truncated>\n\t\t<occluded>{}</occluded>\n\t\t<difficult>{}</difficult>\n\t\t<bndbox>\n\t\t\t<xmin>{}</xmin>\n\t\t\t<ymin>{}</ymin>\n\t\t\t<xmax>{}</xmax>\n\t\t\t<ymax>{}</ymax>\n\t\t</bndbox>\n\t</object>\n",
                escape(&o.name),
                escape(&o.pose),
                u8::from(o.truncated),
                u8::from(o.occluded),
                u8::from(o.difficult),
                o.bbox[0],
                o.bbox[1],
                o.bbox[2],
                o.bbox[3]
            );
        }
        s + "</annotation>\n"
    }
}

/// The VOC colour map (`labelcolormap.m`): index → RGB.
pub fn palette() -> [[u8; 3]; 256] {
    std::array::from_fn(|i| {
        let (mut r, mut g, mut b, mut c) = (0u8, 0u8, 0u8, i);
        for j in 0..8 {
            r |= ((c & 1) as u8) << (7 - j);
            g |= (((c >> 1) & 1) as u8) << (7 - j);
            b |= (((c >> 2) & 1) as u8) << (7 - j);
            c >>= 3;
        }
        [r, g, b]
    })
}

/// A label map: one class index per pixel, row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LabelMap {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Class indices.
    pub labels: Vec<u8>,
}

impl LabelMap {
    /// Reads a VOC `SegmentationClass` PNG: palette colours are mapped back
    /// to their index through the VOC colour map (the decoder expands the
    /// palette); a grey-scale PNG is taken as indices directly.
    ///
    /// # Errors
    /// [`Error::Missing`], [`Error::Image`] if it does not decode,
    /// [`Error::Format`] for a colour outside the VOC palette.
    pub fn read_png(path: &Path) -> Result<LabelMap> {
        let bytes = read(path, "segmentation PNG")?;
        let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
            .map_err(|e| Error::Image { path: path.to_path_buf(), message: e.to_string() })?;
        let (width, height) = (img.width() as usize, img.height() as usize);
        if let image::DynamicImage::ImageLuma8(g) = &img {
            return Ok(LabelMap { width, height, labels: g.as_raw().clone() });
        }
        let inverse: std::collections::HashMap<[u8; 3], u8> =
            palette().iter().enumerate().map(|(i, c)| (*c, i as u8)).collect();
        let rgb = img.to_rgb8();
        let mut labels = Vec::with_capacity(width * height);
        for (k, p) in rgb.pixels().enumerate() {
            match inverse.get(&p.0) {
                Some(&l) => labels.push(l),
                None => {
                    return Err(format(
                        path,
                        format!(
                            "pixel ({}, {}) has colour {:?}, not in the VOC palette",
                            k % width,
                            k / width,
                            p.0
                        ),
                    ))
                }
            }
        }
        Ok(LabelMap { width, height, labels })
    }

    /// Encodes as an 8-bit palette PNG with the VOC colour map.
    pub fn to_png(&self) -> Vec<u8> {
        let pal: Vec<u8> = palette().iter().flatten().copied().collect();
        crate::png::indexed(self.width as u32, self.height as u32, &self.labels, &pal)
    }
}

/// The ids of a list file (`ImageSets/.../*.txt`): the first word of every
/// non-empty line; with `flags`, the second word as an integer too
/// (`car_train.txt`: 1 present, −1 absent, 0 difficult only).
///
/// # Errors
/// [`Error::Missing`], or [`Error::Format`] naming the line for a missing
/// or non-integer flag.
pub fn read_list(path: &Path, flags: bool) -> Result<Vec<(String, i32)>> {
    let bytes = read(path, "image list")?;
    let text = String::from_utf8(bytes).map_err(|_| format(path, "not UTF-8"))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        let Some(id) = w.next() else { continue };
        let flag = if flags {
            let f = w
                .next()
                .ok_or_else(|| format(path, format!("line {}: no flag after {id:?}", k + 1)))?;
            f.parse::<i32>().map_err(|_| {
                format(path, format!("line {}: flag {f:?} is not an integer", k + 1))
            })?
        } else {
            1
        };
        out.push((id.to_string(), flag));
    }
    Ok(out)
}

/// The text of a list file.
pub fn list_text(ids: &[(String, Option<i32>)]) -> String {
    let mut s = String::new();
    for (id, f) in ids {
        match f {
            Some(f) => s += &format!("{id} {f:>2}\n"),
            None => s += &format!("{id}\n"),
        }
    }
    s
}

/// Loads an image (JPEG or PNG by content) as RGB.
///
/// # Errors
/// [`Error::Missing`], [`Error::Image`].
pub fn read_image(path: &Path) -> Result<RgbImage> {
    let bytes = read(path, "image")?;
    image::load_from_memory(&bytes)
        .map(|i| i.to_rgb8())
        .map_err(|e| Error::Image { path: path.to_path_buf(), message: e.to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_has_the_known_colours() {
        let p = palette();
        assert_eq!(p[0], [0, 0, 0]);
        assert_eq!(p[1], [128, 0, 0]);
        assert_eq!(p[7], [128, 128, 128]); // car
        assert_eq!(p[15], [192, 128, 128]); // person
        assert_eq!(p[255], [224, 224, 192]); // void
        let mut seen = std::collections::HashSet::new();
        assert!(p.iter().all(|c| seen.insert(*c)), "colours are unique");
    }

    #[test]
    fn xml_parses_a_voc_annotation_and_round_trips() {
        let text = r#"<?xml version="1.0"?>
<annotation>
  <folder>VOC2011</folder><filename>2008_000027.jpg</filename>
  <!-- a comment -->
  <size><width>500</width><height>375</height><depth>3</depth></size>
  <segmented>1</segmented>
  <object><name>car</name><pose>Left</pose><truncated>0</truncated><difficult>0</difficult>
    <bndbox><xmin>12</xmin><ymin>40.5</ymin><xmax>300</xmax><ymax>280</ymax></bndbox></object>
  <object><name>person</name><truncated>1</truncated>
    <bndbox><xmin>1</xmin><ymin>1</ymin><xmax>20</xmax><ymax>30</ymax></bndbox></object>
</annotation>"#;
        let a = VocAnnotation::parse(text, Path::new("a.xml")).unwrap();
        assert_eq!((a.width, a.height, a.segmented), (500, 375, true));
        assert_eq!(a.objects.len(), 2);
        assert_eq!(a.objects[0].bbox, [12.0, 40.5, 300.0, 280.0]);
        assert!(a.objects[1].truncated && !a.objects[1].occluded);
        let b = VocAnnotation::parse(&a.to_xml(), Path::new("b.xml")).unwrap();
        assert_eq!(a, b);
        for bad in [
            "<annotation><size><width>5</width></size>",
            "<annotation></size></annotation>",
            "<annotation><size><width>x</width><height>2</height></size></annotation>",
            "<foo/>",
            "<annotation><size><width>5</width><height>5</height></size><object><name>a</name></object></annotation>",
            "<annotation><size><width>5</width><height>5</height></size><object><name>a</name><bndbox><xmin>9</xmin><ymin>1</ymin><xmax>2</xmax><ymax>3</ymax></bndbox></object></annotation>",
        ] {
            let e = VocAnnotation::parse(bad, Path::new("bad.xml")).unwrap_err();
            assert!(e.to_string().starts_with("bad.xml: "), "{e}");
        }
        // Errors name the element, and the parser's say where.
        let e = VocAnnotation::parse(
            "<annotation><size><width>5</width><height>q</height></size></annotation>",
            Path::new("h.xml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("h.xml") && e.contains("<height>"), "{e}");
        let e =
            VocAnnotation::parse("<annotation>\n<size></width></annotation>", Path::new("t.xml"))
                .unwrap_err()
                .to_string();
        assert!(e.contains("t.xml") && e.contains("2:"), "line 2 named: {e}");
        // Entities are read; a nesting deeper than 64 is refused.
        let amp = text.replace("<name>car</name>", "<name>car &amp; van</name>");
        let a = VocAnnotation::parse(&amp, Path::new("a.xml")).unwrap();
        assert_eq!(a.objects[0].name, "car & van");
        let deep = format!("<annotation>{}{}</annotation>", "<a>".repeat(70), "</a>".repeat(70));
        let e = VocAnnotation::parse(&deep, Path::new("d.xml")).unwrap_err().to_string();
        assert!(e.contains("deeper than 64"), "{e}");
    }

    /// The fuzz target's property on stable: mutated annotations parse or
    /// fail, never panic, and what parses survives a round trip.
    #[test]
    fn mutated_annotations_never_panic() {
        let a = VocAnnotation {
            filename: "x.jpg".into(),
            width: 50,
            height: 40,
            segmented: true,
            objects: vec![VocObject {
                name: "car".into(),
                pose: "Left".into(),
                truncated: true,
                occluded: false,
                difficult: false,
                bbox: [1.0, 2.0, 30.0, 20.0],
            }],
        };
        let text = a.to_xml().into_bytes();
        let mut seed = 99u64;
        for _ in 0..20_000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let mut b = text.clone();
            let i = (seed as usize >> 4) % b.len();
            match seed % 3 {
                0 => b[i] = (seed >> 40) as u8,
                1 => {
                    b.remove(i);
                }
                _ => b.truncate(i),
            }
            let t = String::from_utf8_lossy(&b);
            if let Ok(p) = VocAnnotation::parse(&t, Path::new("m.xml")) {
                let q = VocAnnotation::parse(&p.to_xml(), Path::new("m.xml")).unwrap();
                assert_eq!(p.objects.len(), q.objects.len());
            }
        }
    }
}
