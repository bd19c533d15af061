// Vigil's recording folder format (README.md, "Recording folder format").

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <png.h>
#include <tiffio.h>

#include "perception/readers.h"
#include "perception/sensor_yaml.h"
#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::perception {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) {
    const size_t a = field.find_first_not_of(" \t\r");
    const size_t b = field.find_last_not_of(" \t\r");
    fields.push_back(a == std::string::npos ? "" : field.substr(a, b - a + 1));
  }
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

bool ParseNumber(const std::string& text, double& value) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  value = std::strtod(text.c_str(), &end);
  return end && *end == '\0' && errno != ERANGE;
}

// One CSV row of a stream: a camera's image file, or a laser's ranges or
// the joint values parsed (NaN where a field does not parse: a few bytes a
// value, where the text's fields as strings took 34 times the file).
struct Row {
  double stamp_s = 0.0;
  std::string file;             // camera rows
  std::vector<double> numbers;  // laser and joint rows, after the stamp
  int line = 0;
  bool malformed = false;
  bool out_of_line = false;  // a stamp that breaks with its stream (MarkOutOfLine)
};

struct Stream {
  int sensor = -1;  // -1: joint states
  fs::path csv;
  std::vector<Row> rows;
  size_t next = 0;
};

// Decoding a depth image: libpng and libtiff directly, with their own
// messages silenced (a corrupt body is a counted skip, not a line on
// stderr), and the size read from the header and checked against the
// sensor's before anything is allocated (a 20 000 × 20 000 image of a few
// kilobytes would take 800 MB first).
enum class Decoded { kOk, kUnreadable, kWrongSize, kUnsupported };

// A 16-bit greyscale PNG, × scale.
Decoded ReadPng(const fs::path& file, int width, int height, float scale, std::vector<float>& values) {
  FILE* f = std::fopen(file.c_str(), "rb");
  if (!f) return Decoded::kUnreadable;
  png_structp png = png_create_read_struct(
      PNG_LIBPNG_VER_STRING, nullptr, [](png_structp p, png_const_charp) { png_longjmp(p, 1); },
      [](png_structp, png_const_charp) {});
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  Decoded result = Decoded::kUnreadable;
  std::vector<std::uint16_t> row;
  if (png && info && setjmp(png_jmpbuf(png)) == 0) {
    png_init_io(png, f);
    png_read_info(png, info);
    if (static_cast<int>(png_get_image_width(png, info)) != width ||
        static_cast<int>(png_get_image_height(png, info)) != height) {
      result = Decoded::kWrongSize;
    } else if (png_get_color_type(png, info) != PNG_COLOR_TYPE_GRAY || png_get_bit_depth(png, info) != 16 ||
               png_get_interlace_type(png, info) != PNG_INTERLACE_NONE) {
      result = Decoded::kUnsupported;
    } else {
      png_set_swap(png);  // PNG stores 16-bit samples big-endian
      row.resize(width);
      values.resize(static_cast<size_t>(width) * height);
      for (int v = 0; v < height; ++v) {
        png_read_row(png, reinterpret_cast<png_bytep>(row.data()), nullptr);
        for (int u = 0; u < width; ++u) values[static_cast<size_t>(v) * width + u] = row[u] * scale;
      }
      result = Decoded::kOk;
    }
  }
  png_destroy_read_struct(png ? &png : nullptr, info ? &info : nullptr, nullptr);
  std::fclose(f);
  return result;
}

// A one-channel TIFF in strips: 16-bit unsigned (× scale) or 32-bit float
// (metres).
Decoded ReadTiff(const fs::path& file, int width, int height, float scale, std::vector<float>& values) {
  TIFFSetErrorHandler(nullptr);
  TIFFSetWarningHandler(nullptr);
  TIFF* tif = TIFFOpen(file.c_str(), "r");
  if (!tif) return Decoded::kUnreadable;
  std::uint32_t w = 0, h = 0;
  std::uint16_t bits = 1, samples = 1, format = SAMPLEFORMAT_UINT;
  Decoded result = Decoded::kOk;
  if (TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w) != 1 || TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h) != 1) {
    result = Decoded::kUnreadable;
  } else if (static_cast<int>(w) != width || static_cast<int>(h) != height) {
    result = Decoded::kWrongSize;
  } else {
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bits);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &samples);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
    const bool u16 = bits == 16 && format == SAMPLEFORMAT_UINT, f32 = bits == 32 && format == SAMPLEFORMAT_IEEEFP;
    if (samples != 1 || (!u16 && !f32) || TIFFIsTiled(tif) ||
        TIFFScanlineSize64(tif) != static_cast<std::uint64_t>(width) * (bits / 8)) {
      result = Decoded::kUnsupported;
    } else {
      std::vector<std::uint8_t> line(static_cast<size_t>(width) * (bits / 8));
      values.resize(static_cast<size_t>(width) * height);
      for (int v = 0; v < height && result == Decoded::kOk; ++v) {
        if (TIFFReadScanline(tif, line.data(), static_cast<std::uint32_t>(v)) < 0) {
          result = Decoded::kUnreadable;
          break;
        }
        for (int u = 0; u < width; ++u) {
          float value;
          if (u16) {
            std::uint16_t raw;
            std::memcpy(&raw, line.data() + 2 * u, 2);
            value = raw * scale;
          } else {
            std::memcpy(&value, line.data() + 4 * u, 4);
          }
          values[static_cast<size_t>(v) * width + u] = value;
        }
      }
    }
  }
  TIFFClose(tif);
  return result;
}

// Reads a CSV of "stamp_s,..." rows. A first line whose first field is not a
// number is a header. Rows that are cut short or do not parse are kept as
// malformed, to be counted when their turn comes.
std::vector<Row> ReadRows(const fs::path& csv, size_t expected_fields, bool numeric,
                          std::vector<std::string>* header) {
  RequireFileToReadWhole(csv);
  std::ifstream in(csv);
  if (!in) throw InputError(csv.string() + ": cannot open file");
  std::vector<Row> rows;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<std::string> fields = SplitCsv(line);
    Row row;
    row.line = number;
    double stamp = 0.0;
    if (!ParseNumber(fields[0], stamp)) {
      if (rows.empty() && number == 1) {
        if (header) {
          *header = std::vector<std::string>(fields.begin() + 1, fields.end());
          if (expected_fields == 0) expected_fields = header->size();
        }
        continue;
      }
      row.malformed = true;
    }
    row.stamp_s = stamp;
    if (expected_fields && fields.size() - 1 != expected_fields) row.malformed = true;
    if (numeric) {
      row.numbers.resize(fields.size() - 1);
      for (size_t i = 1; i < fields.size(); ++i) {
        double value = 0.0;
        // "nan", "inf" parse; anything else unreadable is NaN.
        row.numbers[i - 1] = ParseNumber(fields[i], value) ? value : std::numeric_limits<double>::quiet_NaN();
      }
    } else if (fields.size() > 1) {
      row.file = fields[1];
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

// Marks the rows whose stamps break with their stream's timeline for a
// moment: up to kExcursion rows in a row that do not follow on from the
// row before them (within StreamClock::kJumpS, plus the stream's median
// period per row ahead), after which the stream comes back; and, at either end,
// one row that breaks with the two beyond it. A stream that does not come
// back has jumped (StreamClock re-bases it) or paused.
void MarkOutOfLine(const std::vector<Row*>& timed) {
  constexpr size_t kExcursion = 3;
  const size_t n = timed.size();
  if (n < 3) return;
  std::vector<double> steps;
  for (size_t k = 1; k < n; ++k) {
    const double step = timed[k]->stamp_s - timed[k - 1]->stamp_s;
    if (step > 0) steps.push_back(step);
  }
  const double period = Median(std::move(steps));
  // Whether row b (after a) follows on from row a (a step back within
  // kJumpS is a reordered row, which InTimeOrder skips).
  const auto follows = [&](size_t a, size_t b) {
    const double step = timed[b]->stamp_s - timed[a]->stamp_s;
    return step >= -StreamClock::kJumpS && step <= StreamClock::kJumpS + static_cast<double>(b - a) * period;
  };
  size_t good = 0;
  if (!follows(0, 1) && follows(1, 2)) {
    timed[0]->out_of_line = true;
    good = 1;
  }
  for (size_t k = good + 1; k < n;) {
    if (follows(good, k)) {
      good = k++;
      continue;
    }
    size_t back = 0;
    for (size_t j = k + 1; j < n && j <= k + kExcursion && !back; ++j) {
      if (follows(good, j)) back = j;
    }
    if (back) {
      for (size_t i = k; i < back; ++i) timed[i]->out_of_line = true;
      good = back;
      k = back + 1;
    } else if (k == n - 1 && follows(k - 2, k - 1)) {
      timed[k]->out_of_line = true;  // the last row
      break;
    } else {
      good = k++;  // a jump or a pause: the rows after it follow it
    }
  }
}

class FolderReader : public RecordingReader {
 public:
  FolderReader(const fs::path& folder, const robot::Model* model) : folder_(folder) {
    const YamlReader yaml(folder / "manifest.yaml");
    const YAML::Node root = yaml.Load();
    yaml.CheckKeys(root, "", {"format", "sensors", "frames", "joint_states"});
    if (root["format"] && yaml.String(root["format"], "format") != "vigil-recording-1") {
      yaml.Fail(root["format"], "format", "expected vigil-recording-1");
    }
    rig_ = ReadSensorRig(yaml, yaml.Required(root, "sensors"), model);
    stats_.sensors.resize(rig_.sensors.size());
    if (const YAML::Node frames = root["frames"]) {
      if (!frames.IsMap()) yaml.Fail(frames, "frames", "expected a map of sensor: index.csv");
      for (const auto& entry : frames) {
        const std::string name = entry.first.Scalar();
        const int s = rig_.Find(name);
        if (s < 0) {
          yaml.Fail(entry.first, "frames", "'" + name + "' is not a sensor of the manifest");
        }
        Stream stream;
        stream.sensor = s;
        stream.csv = yaml.Path(yaml.String(entry.second, "frames." + name));
        const Sensor& sensor = rig_.sensors[s];
        const size_t fields = sensor.type == SensorType::kDepthCamera ? 1 : sensor.num_rays();
        try {
          stream.rows = ReadRows(stream.csv, fields, sensor.type == SensorType::kLaserScanner, nullptr);
        } catch (const InputError& e) {
          throw InputError(yaml.file().string() + ": frames." + name + ": " + e.what());
        }
        streams_.push_back(std::move(stream));
      }
    }
    if (const YAML::Node joints = root["joint_states"]) {
      Stream stream;
      stream.csv = yaml.Path(yaml.String(joints, "joint_states"));
      try {
        stream.rows = ReadRows(stream.csv, 0, true, &joint_names_);
      } catch (const InputError& e) {
        throw InputError(yaml.file().string() + ": joint_states: " + e.what());
      }
      if (joint_names_.empty()) {
        throw InputError(stream.csv.string() + ": expected a header row \"stamp_s,<joint names>\"");
      }
      for (size_t i = 0; i < joint_names_.size(); ++i) {
        if (std::find(joint_names_.begin(), joint_names_.begin() + i, joint_names_[i]) != joint_names_.begin() + i) {
          throw InputError(stream.csv.string() + ": the header names joint '" + joint_names_[i] + "' twice");
        }
      }
      streams_.push_back(std::move(stream));
    }

    // A folder's stamps are its only clock. The streams are merged by
    // stamp, so a clock that jumps back is re-based here, before the merge
    // (StreamClock): its later frames keep their place in time. Stamps that
    // break with their stream for a moment are bad stamps, not a jump:
    // re-basing on one would shift every later frame (MarkOutOfLine).
    for (Stream& stream : streams_) {
      std::vector<Row*> timed;
      for (Row& row : stream.rows) {
        if (!row.malformed && std::isfinite(row.stamp_s)) timed.push_back(&row);
      }
      MarkOutOfLine(timed);
      StreamClock clock;
      StreamStats jumps;
      for (Row* row : timed) {
        // (A row to skip is merged at once: its stamp must not hold up
        // the rows after it.)
        row->stamp_s = row->out_of_line ? -INFINITY : clock.Correct(row->stamp_s, NAN, jumps);
      }
      StreamStats& s = StatsOf(stream.sensor);
      s.clock_jumps = jumps.clock_jumps;
      s.largest_clock_jump_s = jumps.largest_clock_jump_s;
      s.first_clock_jump_at_s = jumps.first_clock_jump_at_s;
    }
  }

  const SensorRig& rig() const override { return rig_; }
  std::string format() const override { return "folder"; }
  bool has_joint_states() const override { return !joint_names_.empty(); }

  bool Next(RecordedMessage& out) override {
    while (true) {
      // Merge the streams by the stamp at their heads; each stream stays in
      // file order, so time going backwards shows up per stream. On equal
      // stamps the joint state comes first: it applies to the frames of
      // its stamp.
      Stream* best = nullptr;
      for (Stream& s : streams_) {
        if (s.next >= s.rows.size()) continue;
        if (!best) {
          best = &s;
          continue;
        }
        const double stamp = s.rows[s.next].stamp_s;
        const double best_stamp = best->rows[best->next].stamp_s;
        if (stamp < best_stamp || (stamp == best_stamp && s.sensor < 0)) best = &s;
      }
      if (!best) return false;
      const Row& row = best->rows[best->next++];
      StreamStats& s = best->sensor < 0 ? stats_.joint_states : stats_.sensors[best->sensor];
      if (row.malformed) {
        ++s.messages;
        ++s.skipped["malformed line"];
        continue;
      }
      if (row.out_of_line) {
        ++s.messages;
        ++s.skipped["stamp out of line with its stream"];
        continue;
      }
      double stamp = row.stamp_s;
      if (!InTimeOrder(best->sensor, stamp)) continue;
      if (best->sensor < 0) {
        if (!ParseJoints(row, out)) continue;
        return true;
      }
      if (!ReadFrame(*best, row, out.frame)) continue;
      out.kind = RecordedMessage::Kind::kFrame;
      if (Accept(out.frame)) return true;
    }
  }

 private:
  bool ParseJoints(const Row& row, RecordedMessage& out) {
    JointStateSample sample;
    sample.stamp_s = row.stamp_s;
    sample.names = joint_names_;
    for (const double value : row.numbers) {
      if (!JointValueOk(value)) return false;
      sample.positions.push_back(value);
    }
    CountJointState(row.stamp_s);
    out.kind = RecordedMessage::Kind::kJointState;
    out.joints = std::move(sample);
    return true;
  }

  // Fills frame from the row's image file or inline ranges; counts and
  // returns false when the image cannot be used.
  bool ReadFrame(const Stream& stream, const Row& row, DepthFrame& frame) {
    const Sensor& sensor = rig_.sensors[stream.sensor];
    frame.sensor = stream.sensor;
    frame.stamp_s = row.stamp_s;
    if (sensor.type == SensorType::kLaserScanner) {
      frame.width = sensor.num_rays();
      frame.height = 1;
      frame.values.resize(frame.width);
      for (int i = 0; i < frame.width; ++i) frame.values[i] = static_cast<float>(row.numbers[i]);
      return true;
    }
    const fs::path image = stream.csv.parent_path() / row.file;
    if (!fs::is_regular_file(image)) {
      CountSkip(stream.sensor, "unreadable image");
      return false;
    }
    std::string extension = image.extension().string();
    for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const bool png = extension == ".png", tiff = extension == ".tif" || extension == ".tiff";
    if (!png && !tiff) {
      CountSkip(stream.sensor, "not a .png, .tif or .tiff image");
      return false;
    }
    frame.width = sensor.camera.width;
    frame.height = sensor.camera.height;
    const float scale = static_cast<float>(sensor.camera.depth_scale);
    switch (png ? ReadPng(image, frame.width, frame.height, scale, frame.values)
                : ReadTiff(image, frame.width, frame.height, scale, frame.values)) {
      case Decoded::kOk:
        return true;
      case Decoded::kUnreadable:
        CountSkip(stream.sensor, "unreadable image");
        return false;
      case Decoded::kWrongSize:
        CountSkip(stream.sensor, "size contradicts the intrinsics");
        return false;
      case Decoded::kUnsupported:
        CountSkip(stream.sensor, "unsupported encoding");
        return false;
    }
    return false;
  }

  fs::path folder_;
  SensorRig rig_;
  std::vector<Stream> streams_;
  std::vector<std::string> joint_names_;
};

}  // namespace

std::unique_ptr<RecordingReader> OpenFolderRecording(const fs::path& folder,
                                                     const robot::Model* model) {
  return std::make_unique<FolderReader>(folder, model);
}

}  // namespace vigil::perception
