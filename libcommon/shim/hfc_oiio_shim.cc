// OpenImageIO behind a C interface (see hfc_oiio_shim.h).
//
// Two OIIO habits need care here:
//  - errors are queued per ImageInput/ImageOutput and globally; one that is never retrieved
//    is printed to stderr when the object dies (or at exit), so every path calls geterror();
//  - PNG and TIFF readers premultiply unassociated alpha by default and the writers divide it
//    out again, which is lossy for 8-bit data; we ask for the file's samples unchanged.
#include "shim/hfc_oiio_shim.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cctype>
#include <cstring>
#include <memory>
#include <new>
#include <cstdlib>
#include <ctime>
#include <string>

extern "C" {
#include "core/hfc_error.h"
}

namespace {

using OIIO::ImageInput;
using OIIO::ImageOutput;
using OIIO::ImageSpec;
using OIIO::TypeDesc;

struct InputHandle {
  // Declared first so that it outlives `in` (members die in reverse order): the reader of an
  // in-memory image keeps using it until close.
  std::unique_ptr<OIIO::Filesystem::IOMemReader> proxy;
  std::unique_ptr<ImageInput> in;
  std::string path;
  std::string label;
  std::string format;
};

// OIIO messages can span lines and repeat the (long) path; keep one short line.
std::string one_line(const std::string &msg, const char *path) {
  // Decoders queue several messages, one per line; the first says what went wrong.
  size_t first = msg.find_first_not_of("\r\n \t");
  std::string s = first == std::string::npos ? std::string() : msg.substr(first);
  s = s.substr(0, s.find('\n'));
  if (path && *path) {
    for (size_t pos; (pos = s.find(path)) != std::string::npos;) s.erase(pos, std::strlen(path));
  }
  std::string out;
  bool space = false;
  for (char c : s) {
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') {
      space = !out.empty();
      continue;
    }
    if (static_cast<unsigned char>(c) < 0x20) continue;
    if (space) out += ' ';
    space = false;
    out += c;
  }
  while (!out.empty() && (out.back() == ':' || out.back() == '.' || out.back() == ' '))
    out.pop_back();
  while (!out.empty() && (out.front() == ':' || out.front() == ' ' || out.front() == '"'))
    out.erase(0, 1);
  // Quote and bracket pairs left empty by removing the path ("file \"\"", "(...)").
  for (const char *pair : {" \"\"", "\"\"", " ()", "()"})
    for (size_t pos; (pos = out.find(pair)) != std::string::npos;)
      out.erase(pos, std::strlen(pair));
  if (out.size() > 160) out = out.substr(0, 157) + "...";
  return out;
}

// Drains the global error queue so that OIIO never prints it at exit.
std::string global_error() { return OIIO::has_error() ? OIIO::geterror() : std::string(); }

std::string format_from_oiio(const char *name) {
  std::string n = name ? name : "";
  if (n == "openexr") return "EXR";
  for (auto &c : n) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return n.empty() ? "image" : n;
}

std::string format_from_ext(const char *path) {
  const char *slash = std::strrchr(path, '/');
  const char *base = slash ? slash + 1 : path;
  const char *dot = std::strrchr(base, '.');
  if (!dot) return "image";
  std::string e = dot + 1;
  for (auto &c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (e == "png") return "PNG";
  if (e == "jpg" || e == "jpeg") return "JPEG";
  if (e == "exr") return "EXR";
  if (e == "tif" || e == "tiff") return "TIFF";
  return "image";
}

TypeDesc to_typedesc(hfc_pixel_type t) {
  switch (t) {
    case HFC_PIXEL_U8:
      return TypeDesc::UINT8;
    case HFC_PIXEL_U16:
      return TypeDesc::UINT16;
    case HFC_PIXEL_F16:
      return TypeDesc::HALF;
    case HFC_PIXEL_F32:
      return TypeDesc::FLOAT;
  }
  return TypeDesc::UNKNOWN;
}

hfc_pixel_type from_typedesc(TypeDesc t) {
  if (t == TypeDesc::UINT8) return HFC_PIXEL_U8;
  if (t == TypeDesc::UINT16) return HFC_PIXEL_U16;
  if (t == TypeDesc::HALF) return HFC_PIXEL_F16;
  return HFC_PIXEL_F32;
}

int corrupt(const char *label, const std::string &format, const std::string &reason) {
  if (format == "image")
    return hfc_error_set(HFC_EFORMAT, "%s: not a readable image file%s%s%s", label,
                         reason.empty() ? "" : " (", reason.c_str(), reason.empty() ? "" : ")");
  return hfc_error_set(HFC_EFORMAT, "%s: truncated or corrupt %s file%s%s%s", label, format.c_str(),
                       reason.empty() ? "" : " (", reason.c_str(), reason.empty() ? "" : ")");
}

}  // namespace

// Fills spec from the opened image's header and hands the caller a handle that takes proxy (may
// be null) and in. May throw std::bad_alloc, before *out is set and with both still the
// caller's (taken by reference, moved only into the new handle).
static void publish(std::unique_ptr<OIIO::Filesystem::IOMemReader> &&proxy,
                    std::unique_ptr<ImageInput> &&in, const char *path, const char *label,
                    const std::string &fmt, hfc_oiio_spec *spec, hfc_oiio_input **out) {
  const ImageSpec &s = in->spec();
  spec->width = s.width;
  spec->height = s.height;
  spec->channels = s.nchannels;
  spec->type = from_typedesc(s.format);
  std::snprintf(spec->format, sizeof spec->format, "%s", fmt.c_str());
  auto *h = new InputHandle{std::move(proxy), std::move(in), path, label, fmt};
  *out = reinterpret_cast<hfc_oiio_input *>(h);
}

extern "C" int hfc_oiio_input_open(const char *path, const char *label, hfc_oiio_input **out,
                                   hfc_oiio_spec *spec) {
  *out = nullptr;
  std::memset(spec, 0, sizeof *spec);
  try {
    ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = ImageInput::open(path, &config);
    if (!in) {
      std::string err = one_line(global_error(), path);
      return corrupt(label, format_from_ext(path), err);
    }
    const ImageSpec &s = in->spec();
    std::string fmt = format_from_oiio(in->format_name());
    if (s.width <= 0 || s.height <= 0 || s.depth > 1 || s.nchannels <= 0) {
      in->geterror();
      global_error();
      return hfc_error_set(HFC_EFORMAT,
                           "%s: %s file has an unsupported size %dx%dx%d with %d channels", label,
                           fmt.c_str(), s.width, s.height, s.depth, s.nchannels);
    }
    if (s.width > HFC_IMAGE_MAX_DIM || s.height > HFC_IMAGE_MAX_DIM) {
      in->geterror();
      global_error();
      return hfc_error_set(HFC_ERANGE, "%s: image size %dx%d exceeds the limit of %d", label,
                           s.width, s.height, HFC_IMAGE_MAX_DIM);
    }
    publish(std::unique_ptr<OIIO::Filesystem::IOMemReader>(), std::move(in), path, label, fmt,
            spec, out);
    return HFC_OK;
  } catch (const std::bad_alloc &) {
    global_error();
    return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
  } catch (const std::exception &e) {
    global_error();
    return corrupt(label, format_from_ext(path), one_line(e.what(), path));
  } catch (...) {
    global_error();
    return hfc_error_set(HFC_EINTERNAL, "%s: unknown exception in OpenImageIO", label);
  }
}

// Same as hfc_oiio_input_open for an encoded image in memory (a glTF bufferView). OIIO picks the
// reader from the name's extension, so the caller passes a name like "mem.jpg".
extern "C" int hfc_oiio_input_open_mem(const void *data, size_t n, const char *name,
                                       const char *label, hfc_oiio_input **out,
                                       hfc_oiio_spec *spec) {
  *out = nullptr;
  std::memset(spec, 0, sizeof *spec);
  try {
    auto proxy = std::make_unique<OIIO::Filesystem::IOMemReader>(data, n);
    ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    // The readers take the proxy from the configuration hint; OIIO 2.4's JPEG reader ignores
    // the one passed to open() and looks for the file instead.
    void *pp = proxy.get();
    config.attribute("oiio:ioproxy", TypeDesc::PTR, &pp);
    auto in = ImageInput::open(name, &config, proxy.get());
    if (!in) {
      std::string err = one_line(global_error(), name);
      return corrupt(label, format_from_ext(name), err);
    }
    const ImageSpec &s = in->spec();
    std::string fmt = format_from_oiio(in->format_name());
    if (s.width <= 0 || s.height <= 0 || s.depth > 1 || s.nchannels <= 0 ||
        s.width > HFC_IMAGE_MAX_DIM || s.height > HFC_IMAGE_MAX_DIM) {
      in->geterror();
      global_error();
      return hfc_error_set(HFC_ERANGE, "%s: %s image has an unsupported size %dx%d", label,
                           fmt.c_str(), s.width, s.height);
    }
    publish(std::move(proxy), std::move(in), name, label, fmt, spec, out);
    return HFC_OK;
  } catch (const std::bad_alloc &) {
    global_error();
    return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
  } catch (const std::exception &e) {
    global_error();
    return corrupt(label, format_from_ext(name), one_line(e.what(), name));
  } catch (...) {
    global_error();
    return hfc_error_set(HFC_EINTERNAL, "%s: unknown exception in OpenImageIO", label);
  }
}

extern "C" int hfc_oiio_input_read(hfc_oiio_input *handle, int channels, hfc_pixel_type type,
                                   void *data, size_t row_stride) {
  auto *h = reinterpret_cast<InputHandle *>(handle);
  const char *label = h->label.c_str();
  try {
    TypeDesc td = to_typedesc(type);
    OIIO::stride_t px = static_cast<OIIO::stride_t>(td.size() * static_cast<size_t>(channels));
    bool ok =
        h->in->read_image(0, 0, 0, channels, td, data, px, static_cast<OIIO::stride_t>(row_stride));
    // has_error() also catches what libjpeg reports as a mere warning ("Premature end of JPEG
    // file"), after which it has filled the missing rows with grey and returned success.
    if (!ok || h->in->has_error()) {
      std::string err = h->in->geterror();
      std::string g = global_error();
      if (err.empty()) err = g;
      return corrupt(label, h->format, one_line(err, h->path.c_str()));
    }
    global_error();
    return HFC_OK;
  } catch (const std::bad_alloc &) {
    h->in->geterror();
    global_error();
    return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
  } catch (const std::exception &e) {
    h->in->geterror();
    global_error();
    return corrupt(label, h->format, one_line(e.what(), nullptr));
  } catch (...) {
    h->in->geterror();
    global_error();
    return hfc_error_set(HFC_EINTERNAL, "%s: unknown exception in OpenImageIO", label);
  }
}

extern "C" void hfc_oiio_input_close(hfc_oiio_input *handle) {
  if (!handle) return;
  auto *h = reinterpret_cast<InputHandle *>(handle);
  try {
    h->in->close();
    h->in->geterror();
    global_error();
  } catch (...) {
  }
  delete h;
}

static std::string fixed_datetime() {
  time_t t = 0;
  if (const char *e = std::getenv("SOURCE_DATE_EPOCH"))
    t = static_cast<time_t>(std::strtoll(e, nullptr, 10));
  struct tm tmv;
  gmtime_r(&t, &tmv);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y:%m:%d %H:%M:%S", &tmv);
  return buf;
}

extern "C" int hfc_oiio_write(const char *format_path, const char *file_path, const char *label,
                              const hfc_oiio_write_desc *d) {
  try {
    auto out = ImageOutput::create(format_path);
    if (!out) {
      global_error();
      return hfc_error_set(HFC_EUNSUPPORTED, "%s: no image format for this file extension", label);
    }
    TypeDesc td = to_typedesc(d->type);
    ImageSpec spec(d->width, d->height, d->channels, td);
    spec.attribute("oiio:UnassociatedAlpha", 1);
    // OIIO stamps EXR/TIFF with the wall-clock DateTime when none is given, which makes two runs
    // on the same input differ byte-wise. Outputs must be deterministic, so the stamp is fixed:
    // SOURCE_DATE_EPOCH (the reproducible-builds convention) when set, else the epoch.
    spec.attribute("DateTime", fixed_datetime());
    std::string fmt = out->format_name();
    if (fmt == "png") spec.attribute("png:compressionLevel", d->png_compression);
    if (fmt == "jpeg") spec.attribute("Compression", "jpeg:" + std::to_string(d->jpeg_quality));
    bool ok = out->open(file_path, spec) &&
              out->write_image(td, d->data, static_cast<OIIO::stride_t>(d->pixel_stride),
                               static_cast<OIIO::stride_t>(d->row_stride));
    ok = out->close() && ok;
    // Only the return values count: OIIO 2.4's TIFF writer with libtiff 4.5 queues "failed
    // TIFFWriteCustomDirectory() of the Exif data" for a file it wrote completely.
    if (!ok) {
      std::string err = out->geterror();
      std::string g = global_error();
      if (err.empty()) err = g;
      return hfc_error_set(HFC_EIO, "%s: cannot write %s file (%s)", label,
                           format_from_oiio(fmt.c_str()).c_str(), one_line(err, file_path).c_str());
    }
    global_error();
    return HFC_OK;
  } catch (const std::bad_alloc &) {
    global_error();
    return hfc_error_set(HFC_ENOMEM, "%s: out of memory", label);
  } catch (const std::exception &e) {
    global_error();
    return hfc_error_set(HFC_EIO, "%s: cannot write image (%s)", label,
                         one_line(e.what(), file_path).c_str());
  } catch (...) {
    global_error();
    return hfc_error_set(HFC_EINTERNAL, "%s: unknown exception in OpenImageIO", label);
  }
}
