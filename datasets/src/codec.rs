//! Encoding and decoding of every file kind, with fixed settings so that the same pixels and the
//! same [`Encoding`] always give the same bytes: PNG (RGB8, 8-bit gray labels, 16-bit gray
//! instances), OpenEXR (scan lines, increasing line order; one float32 luminance channel `Y`
//! holding metres, 0 where not valid, so that OpenCV, OpenEXR, imageio and Blender open it as a
//! one-channel float image), and JSON (keys sorted, a final newline; vehicle data with a
//! four-space indent, calibrations with WoodScape's two-space one). Every compression is
//! lossless: the encoding changes sizes and time, never a decoded value.

use std::io::Cursor;
use std::path::Path;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};
use serde::{Deserialize, Serialize};
use svdist_camera::Pose;
use svdist_scenes::SemanticClass;

use crate::error::{DatasetError, Result};

/// The EXR channel that holds the distance: luminance, the one name that every EXR reader
/// (OpenCV's `imread` among them) takes for a one-channel image.
pub const DISTANCE_CHANNEL: &str = "Y";
/// The channels of distance files written before svdist switched to `Y` (still read).
pub const LEGACY_DISTANCE_CHANNEL: &str = "distance";
pub const LEGACY_VALID_CHANNEL: &str = "valid";
/// The header's `comments` attribute: what the file holds.
pub const DISTANCE_COMMENT: &str = "svdist distance: Euclidean distance from the camera's optical centre to the \
     surface seen, metres (float32); 0 where the pixel is not valid (outside the lens's field of view, or sky)";
/// A custom string attribute naming the unit of `Y`.
pub const DISTANCE_UNITS_ATTRIBUTE: &str = "units";

/// How a dataset's PNG and EXR files are compressed (the config's `[encoding]`). Lossless
/// either way; the defaults were chosen by measurement (bench/README.md, "Encoding").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Encoding {
    #[serde(default)]
    pub png: PngCompression,
    #[serde(default)]
    pub exr: ExrCompression,
}

/// PNG's deflate effort (each with the PNG filter that measured best with it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PngCompression {
    /// fdeflate's fast mode, Paeth filter.
    #[default]
    Fast,
    /// zlib level 6, adaptive filter (svdist's encoding before the `[encoding]` key).
    Default,
    /// zlib level 9, adaptive filter.
    Best,
    /// Stored, unfiltered.
    None,
}

/// OpenEXR's lossless compressions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ExrCompression {
    None,
    #[default]
    Rle,
    /// Deflate per scan line.
    Zips,
    /// Deflate per 16 scan lines (svdist's encoding before the `[encoding]` key).
    Zip16,
    /// Wavelet, per 32 scan lines.
    Piz,
}

impl PngCompression {
    pub const ALL: [PngCompression; 4] = [Self::Fast, Self::Default, Self::Best, Self::None];

    fn settings(self) -> (CompressionType, FilterType) {
        match self {
            Self::Fast => (CompressionType::Fast, FilterType::Paeth),
            Self::Default => (CompressionType::Default, FilterType::Adaptive),
            Self::Best => (CompressionType::Best, FilterType::Adaptive),
            Self::None => (CompressionType::Uncompressed, FilterType::NoFilter),
        }
    }
}

impl ExrCompression {
    pub const ALL: [ExrCompression; 5] = [Self::None, Self::Rle, Self::Zips, Self::Zip16, Self::Piz];

    fn compression(self) -> exr::compression::Compression {
        use exr::compression::Compression;
        match self {
            Self::None => Compression::Uncompressed,
            Self::Rle => Compression::RLE,
            Self::Zips => Compression::ZIP1,
            Self::Zip16 => Compression::ZIP16,
            Self::Piz => Compression::PIZ,
        }
    }
}

impl Encoding {
    pub fn is_default(&self) -> bool {
        *self == Encoding::default()
    }

    fn png(self, width: u32, height: u32, data: &[u8], color: ExtendedColorType) -> Vec<u8> {
        let mut out = Vec::new();
        let (compression, filter) = self.png.settings();
        PngEncoder::new_with_quality(&mut out, compression, filter)
            .write_image(data, width, height, color)
            .expect("PNG encoding of an in-memory buffer of the right size cannot fail");
        out
    }

    /// RGB8, 3 bytes a pixel, row-major.
    pub fn rgb_png(self, width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
        assert_eq!(rgb.len(), (width * height * 3) as usize);
        self.png(width, height, rgb, ExtendedColorType::Rgb8)
    }

    /// RGB16 (native-endian samples, as `image` takes them), 6 bytes a pixel.
    pub fn rgb16_png(self, width: u32, height: u32, bytes: &[u8]) -> Vec<u8> {
        assert_eq!(bytes.len(), (width * height * 6) as usize);
        self.png(width, height, bytes, ExtendedColorType::Rgb16)
    }

    pub fn gray8_png(self, width: u32, height: u32, v: &[u8]) -> Vec<u8> {
        assert_eq!(v.len(), (width * height) as usize);
        self.png(width, height, v, ExtendedColorType::L8)
    }

    pub fn gray16_png(self, width: u32, height: u32, v: &[u16]) -> Vec<u8> {
        assert_eq!(v.len(), (width * height) as usize);
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_ne_bytes()).collect();
        self.png(width, height, &bytes, ExtendedColorType::L16)
    }

    /// One float32 `Y` channel of metres, 0 where not valid (`pLinear` off: it is data, not a
    /// colour to quantise), and the header's `comments` and `units` attributes saying so. A valid
    /// distance is never 0 (a surface at the optical centre cannot be seen), so 0 ⇔ invalid loses
    /// nothing.
    pub fn distance_exr(self, width: u32, height: u32, distance: &[f32], valid: &[bool]) -> Vec<u8> {
        use exr::prelude::*;
        assert_eq!(distance.len(), (width * height) as usize);
        assert_eq!(valid.len(), distance.len());
        let y: Vec<f32> = distance
            .iter()
            .zip(valid)
            .map(|(&d, &v)| if v { d } else { 0.0 })
            .collect();
        let mut channel = AnyChannel::new(DISTANCE_CHANNEL, FlatSamples::F32(y));
        channel.quantize_linearly = false;
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![channel]));
        let mut attributes = LayerAttributes {
            comments: Some(Text::from(DISTANCE_COMMENT)),
            ..LayerAttributes::default()
        };
        // One custom attribute only: `other` is a hash map, and one entry keeps the bytes fixed.
        attributes.other.insert(
            Text::from(DISTANCE_UNITS_ATTRIBUTE),
            exr::meta::attribute::AttributeValue::Text(Text::from("m")),
        );
        self.exr_layer(width, height, attributes, channels)
    }

    /// One layer as OpenEXR bytes: scan lines in increasing order, so that the same samples
    /// always give the same bytes.
    pub fn exr_layer(
        self,
        width: u32,
        height: u32,
        attributes: exr::prelude::LayerAttributes,
        channels: exr::prelude::AnyChannels<exr::prelude::FlatSamples>,
    ) -> Vec<u8> {
        use exr::prelude::*;
        let encoding = exr::prelude::Encoding {
            compression: self.exr.compression(),
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        };
        let layer = Layer::new((width as usize, height as usize), attributes, encoding, channels);
        let mut out = Cursor::new(Vec::new());
        Image::from_layer(layer)
            .write()
            .to_buffered(&mut out)
            .expect("EXR encoding of an in-memory image cannot fail");
        out.into_inner()
    }
}

/// [`Encoding::rgb_png`] with the default encoding (previews, charts, predictions).
pub fn encode_rgb_png(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    Encoding::default().rgb_png(width, height, rgb)
}

/// [`Encoding::gray8_png`] with the default encoding.
pub fn encode_gray8_png(width: u32, height: u32, v: &[u8]) -> Vec<u8> {
    Encoding::default().gray8_png(width, height, v)
}

/// [`Encoding::gray16_png`] with the default encoding.
pub fn encode_gray16_png(width: u32, height: u32, v: &[u16]) -> Vec<u8> {
    Encoding::default().gray16_png(width, height, v)
}

/// [`Encoding::distance_exr`] with the default encoding.
pub fn encode_distance_exr(width: u32, height: u32, distance: &[f32], valid: &[bool]) -> Vec<u8> {
    Encoding::default().distance_exr(width, height, distance, valid)
}

/// A colour triple of WoodScape's class-colour JSON as it lies on disk: the JSONs declare
/// `"color_scheme": "BGR"` and WoodScape's generator writes the images with `cv2.imwrite`, which
/// takes its array as B, G, R, so the file's R, G, B are the triple reversed.
pub fn bgr_on_disk(listed: [u8; 3]) -> [u8; 3] {
    [listed[2], listed[1], listed[0]]
}

/// WoodScape's colour view of class ids (rgbLabels), as its generator writes it on disk (the
/// listed BGR triples of `semantic_mapping_9_classes.json` reversed into RGB, [`bgr_on_disk`]):
/// lanemarks (0, 0, 255), person (255, 0, 0). Ids without a class are black.
pub fn rgb_labels(class: &[u8]) -> Vec<u8> {
    let palette: Vec<[u8; 3]> = (0..=255u8)
        .map(|id| SemanticClass::from_id(id).map_or([0, 0, 0], |c| bgr_on_disk(c.rgb())))
        .collect();
    class.iter().flat_map(|&c| palette[c as usize]).collect()
}

/// A decoded distance file.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceImage {
    pub width: u32,
    pub height: u32,
    pub distance: Vec<f32>,
    pub valid: Vec<bool>,
}

/// The first layer of an OpenEXR file with all its channels, or an error naming the file.
pub fn read_exr_layer(
    bytes: &[u8],
    path: &Path,
) -> Result<exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| DatasetError::corrupt(path, format!("not a readable OpenEXR file: {e}")))?;
    Ok(image.layer_data)
}

pub fn decode_distance_exr(bytes: &[u8], path: &Path) -> Result<DistanceImage> {
    use exr::prelude::*;
    let bad = |m: String| DatasetError::corrupt(path, m);
    let layer = read_exr_layer(bytes, path)?;
    let size = layer.size;
    let (width, height) = (size.width() as u32, size.height() as u32);
    let channel = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .ok_or_else(|| bad(format!("OpenEXR file has no `{name}` channel")))
    };
    let has = |name: &str| layer.channel_data.list.iter().any(|c| c.name == *name);
    // svdist's files before the switch to `Y` hold `distance` and `valid`: still read.
    let legacy = !has(DISTANCE_CHANNEL) && has(LEGACY_DISTANCE_CHANNEL);
    let name = if legacy {
        LEGACY_DISTANCE_CHANNEL
    } else {
        DISTANCE_CHANNEL
    };
    let distance: Vec<f32> = match &channel(name)?.sample_data {
        FlatSamples::F32(v) => v.clone(),
        _ => return Err(bad(format!("channel `{name}` is not float32"))),
    };
    let valid: Vec<bool> = if legacy {
        channel(LEGACY_VALID_CHANNEL)?
            .sample_data
            .values_as_f32()
            .map(|v| v != 0.0)
            .collect()
    } else {
        // 0 is "not valid"; anything else (a NaN too, which inspect then reports) is a distance.
        distance.iter().map(|&d| d != 0.0).collect()
    };
    Ok(DistanceImage {
        width,
        height,
        distance,
        valid,
    })
}

/// The width and height an EXR file declares, from its header only.
pub fn exr_size(bytes: &[u8], path: &Path) -> Result<(u32, u32)> {
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| DatasetError::corrupt(path, format!("not a readable OpenEXR file: {e}")))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| DatasetError::corrupt(path, "OpenEXR file has no layer"))?;
    Ok((header.layer_size.width() as u32, header.layer_size.height() as u32))
}

/// Decodes a PNG fully.
pub fn decode_png(bytes: &[u8], path: &Path) -> Result<image::DynamicImage> {
    image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| DatasetError::corrupt(path, format!("not a readable PNG: {e}")))
}

/// Size and colour type of a PNG, from its header only.
pub fn png_header(bytes: &[u8], path: &Path) -> Result<(u32, u32, image::ColorType)> {
    use image::ImageDecoder;
    let d = image::codecs::png::PngDecoder::new(Cursor::new(bytes))
        .map_err(|e| DatasetError::corrupt(path, format!("not a readable PNG: {e}")))?;
    let (w, h) = d.dimensions();
    Ok((w, h, d.color_type()))
}

/// Vehicle data JSON: keys sorted, four-space indent, a final newline (calibrations use
/// WoodScape's two-space layout, `Calibration::to_json`).
pub fn to_json_pretty<T: Serialize>(value: &T) -> Vec<u8> {
    // Through `Value` so that map keys come out sorted whatever the struct order.
    let value = serde_json::to_value(value).expect("svdist's own types always serialise");
    let mut out = Vec::new();
    let formatter = serde_json::ser::PrettyFormatter::with_indent(b"    ");
    let mut ser = serde_json::Serializer::with_formatter(&mut out, formatter);
    value.serialize(&mut ser).expect("a JSON value always serialises");
    out.push(b'\n');
    out
}

/// A pose as calibration files write extrinsics: quaternion (x, y, z, w) and translation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseJson {
    pub quaternion: [f64; 4],
    pub translation: [f64; 3],
}

impl PoseJson {
    pub fn from_pose(p: &Pose) -> PoseJson {
        PoseJson {
            quaternion: p.quaternion_xyzw(),
            translation: p.translation.to_array(),
        }
    }

    pub fn pose(&self) -> Pose {
        Pose::from_xyzw(self.quaternion, self.translation)
    }
}

/// `vehicle_data/{rgb_images,previous_images}/*.json`. WoodScape's files have `timestamp` (µs)
/// and `ego_speed` (km/h); svdist adds the ego pose in the sequence's world frame
/// (vehicle → world), the sequence and the frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleData {
    /// Microseconds since the start of the sequence's scene clock.
    pub timestamp: i64,
    /// km/h.
    pub ego_speed: f64,
    /// Vehicle → world.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ego_pose: Option<PoseJson>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<u64>,
    /// The id that the ego car's body has in `instance_annotations` (svdist), so that a
    /// self-supervised trainer can mask the own car exactly, as a real rig's hand-drawn mask does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ego_body_instance: Option<u16>,
}

impl VehicleData {
    pub fn parse(bytes: &[u8], path: &Path) -> Result<VehicleData> {
        let v: serde_json::Value =
            serde_json::from_slice(bytes).map_err(|e| DatasetError::corrupt(path, format!("not valid JSON: {e}")))?;
        let obj = v
            .as_object()
            .ok_or_else(|| DatasetError::corrupt(path, "must be a JSON object"))?;
        let number = |key: &str| -> Result<f64> {
            match obj.get(key) {
                None => Err(DatasetError::corrupt(path, format!("field `{key}`: missing"))),
                Some(v) => v
                    .as_f64()
                    .or_else(|| v.as_str().and_then(|s| s.trim().parse().ok()))
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        DatasetError::corrupt(path, format!("field `{key}`: must be a finite number, got {v}"))
                    }),
            }
        };
        let timestamp = number("timestamp")?;
        let ego_speed = number("ego_speed")?;
        let ego_pose = match obj.get("ego_pose") {
            None => None,
            Some(p) => {
                let pose: PoseJson = serde_json::from_value(p.clone())
                    .map_err(|e| DatasetError::corrupt(path, format!("field `ego_pose`: {e}")))?;
                let n = pose.quaternion.iter().map(|q| q * q).sum::<f64>().sqrt();
                if !(n - 1.0).abs().lt(&0.01) || pose.translation.iter().any(|t| !t.is_finite()) {
                    return Err(DatasetError::corrupt(
                        path,
                        "field `ego_pose`: not a unit quaternion and a finite translation",
                    ));
                }
                Some(pose)
            }
        };
        Ok(VehicleData {
            timestamp: timestamp.round() as i64,
            ego_speed,
            ego_pose,
            sequence: obj.get("sequence").and_then(|v| v.as_u64()).map(|v| v as usize),
            frame: obj.get("frame").and_then(|v| v.as_u64()),
            ego_body_instance: match obj.get("ego_body_instance") {
                None => None,
                Some(v) => Some(v.as_u64().and_then(|id| u16::try_from(id).ok()).ok_or_else(|| {
                    DatasetError::corrupt(path, format!("field `ego_body_instance`: must be a 16-bit id, got {v}"))
                })?),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_round_trip_bit_exactly() {
        let p = Path::new("x");
        let (w, h) = (5u32, 3u32);
        let distance: Vec<f32> = (0..15)
            .map(|i| if i % 4 == 0 { 0.0 } else { i as f32 * 1.37 + 0.001 })
            .collect();
        let valid: Vec<bool> = (0..15).map(|i| i % 4 != 0).collect();
        let exr = encode_distance_exr(w, h, &distance, &valid);
        assert_eq!(
            exr,
            encode_distance_exr(w, h, &distance, &valid),
            "same input, same bytes"
        );
        let d = decode_distance_exr(&exr, p).unwrap();
        assert_eq!((d.width, d.height), (w, h));
        assert_eq!(d.distance, distance);
        assert_eq!(d.valid, valid);
        assert_eq!(exr_size(&exr, p).unwrap(), (w, h));
        let ids: Vec<u16> = (0..15).map(|i| i * 4001).collect();
        let png16 = encode_gray16_png(w, h, &ids);
        let back = decode_png(&png16, p).unwrap().into_luma16();
        assert_eq!(back.into_raw(), ids);
        assert_eq!(png_header(&png16, p).unwrap(), (w, h, image::ColorType::L16));
        assert!(decode_png(&png16[..png16.len() / 2], p).is_err());
    }

    /// Every `[encoding]` is lossless: the same samples come back from every PNG and EXR setting,
    /// including distances that need every bit of a float.
    #[test]
    fn every_encoding_decodes_to_the_same_samples() {
        let p = Path::new("x");
        let (w, h) = (37u32, 21u32);
        let n = (w * h) as usize;
        let distance: Vec<f32> = (0..n)
            .map(|i| {
                if i % 7 == 0 {
                    0.0
                } else {
                    f32::from_bits(0x3f80_0000 + (i as u32).wrapping_mul(2_654_435_761) % 0x0100_0000)
                }
            })
            .collect();
        let valid: Vec<bool> = (0..n).map(|i| i % 7 != 0).collect();
        let rgb: Vec<u8> = (0..3 * n).map(|i| (i * 131 % 251) as u8).collect();
        let ids: Vec<u16> = (0..n).map(|i| (i * 4001 % 65521) as u16).collect();
        for png in PngCompression::ALL {
            for exr in ExrCompression::ALL {
                let e = Encoding { png, exr };
                let d = decode_distance_exr(&e.distance_exr(w, h, &distance, &valid), p).unwrap();
                assert_eq!(
                    (d.distance.as_slice(), d.valid.as_slice()),
                    (distance.as_slice(), valid.as_slice()),
                    "{e:?}"
                );
                let back = decode_png(&e.rgb_png(w, h, &rgb), p).unwrap().into_rgb8().into_raw();
                assert_eq!(back, rgb, "{e:?}");
                let back = decode_png(&e.gray16_png(w, h, &ids), p)
                    .unwrap()
                    .into_luma16()
                    .into_raw();
                assert_eq!(back, ids, "{e:?}");
            }
        }
    }
}
