#include "io/output_dir.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/sha256.hpp"
#include "scene/scene.hpp"  // clip

namespace keyhole::io {

namespace fs = std::filesystem;

namespace {

std::runtime_error sys_error(const std::string& what, const fs::path& p, int err = errno) {
  return std::runtime_error(what + " " + p.string() + ": " + std::strerror(err));
}

// Field 22 of /proc/PID/stat, the start time in clock ticks since boot: with the pid
// it names one process, even after the pid is reused. Empty when there is none.
std::string start_time(const std::string& pid) {
  std::ifstream f("/proc/" + pid + "/stat");
  std::string text;
  if (!f || !std::getline(f, text)) return {};
  const std::size_t close = text.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return {};
  std::istringstream is(text.substr(close + 1));
  std::string field;
  for (int i = 3; i <= 22; ++i)
    if (!(is >> field)) return {};
  return field;
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// A staging or set-aside folder name beside `name`: .<name>.keyhole-<kind>.<pid>.<start>.<hex>
struct Leftover {
  std::string kind, pid, start;
};
bool parse_leftover(const std::string& entry, const std::string& name, Leftover& out) {
  const std::string prefix = "." + name + ".keyhole-";
  if (entry.rfind(prefix, 0) != 0) return false;
  std::vector<std::string> parts;
  std::string rest = entry.substr(prefix.size());
  for (std::size_t start = 0;;) {
    const std::size_t dot = rest.find('.', start);
    parts.push_back(rest.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (parts.size() != 4 || (parts[0] != "staging" && parts[0] != "old") || !all_digits(parts[1]) ||
      !all_digits(parts[2]) || parts[3].empty())
    return false;
  out = {parts[0], parts[1], parts[2]};
  return true;
}

bool is_real_dir(const fs::path& p) {
  struct stat st;
  return lstat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

bool is_empty_dir(const fs::path& p) {
  std::error_code ec;
  return is_real_dir(p) && fs::is_empty(p, ec) && !ec;
}

// A staging folder that a crash stopped while its marker was being written: nothing
// in it but that (partial) file.
bool only_marker(const fs::path& p) {
  std::error_code ec;
  int n = 0;
  for (const auto& e : fs::directory_iterator(p, ec)) {
    if (++n > 1 || e.path().filename() != kMarkerName || !e.is_regular_file()) return false;
  }
  return n == 1 && !ec;
}

std::string random_hex() {
  std::random_device rd;
  char b[16];
  std::snprintf(b, sizeof b, "%08x", static_cast<unsigned>(rd()));
  return b;
}

void fsync_path(const fs::path& p, bool dir, FaultPoint& faults) {
  const int fd = open(p.c_str(), O_RDONLY | O_CLOEXEC | (dir ? O_DIRECTORY : 0));
  if (fd < 0) throw sys_error("cannot open", p);
  faults.op();
  const int rc = fsync(fd);
  const int err = errno;
  close(fd);
  if (rc != 0) throw sys_error("cannot fsync", p, err);
}

void rename_counted(const fs::path& from, const fs::path& to, unsigned flags, FaultPoint& faults) {
  faults.op();
  if (renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), flags) != 0)
    throw std::system_error(errno, std::generic_category(), "cannot rename " + from.string() + " to " + to.string());
}

// What the target's run.json says keyhole wrote there: path -> SHA-256 (run.json
// itself apart). Empty for a folder with a marker alone: then nothing in it but the
// marker is known to be keyhole's, and everything else is kept.
std::map<std::string, std::string> manifest_of(const fs::path& target) {
  std::map<std::string, std::string> m;
  if (!has_run_record(target)) return m;
  std::ifstream f(target / kRunRecordName);
  std::stringstream ss;
  ss << f.rdbuf();
  const auto j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (!j.is_object() || !j.contains("files_sha256") || !j["files_sha256"].is_object()) return m;
  for (const auto& [rel, sum] : j["files_sha256"].items())
    if (sum.is_string()) m.emplace(rel, sum.get<std::string>());
  return m;
}

// "a, b, c" of at most 10 names, then how many more
std::string name_list(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size() && i < 10; ++i) s += (i ? ", " : "") + clip(v[i], 200);
  if (v.size() > 10) s += ", ... (" + std::to_string(v.size()) + " in all)";
  return s;
}

// Whether `p` is a regular file whose SHA-256 is `sum` (a FIFO or a folder is never
// read).
bool unchanged(const fs::path& p, const std::string& sum) {
  struct stat st;
  if (lstat(p.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  try {
    return sha256_file(p) == sum;
  } catch (const std::exception&) {
    return false;
  }
}

bool exists_no_follow(const fs::path& p) {
  struct stat st;
  return lstat(p.c_str(), &st) == 0;
}

// The files of `target` that keyhole wrote and the user changed since (listed in its
// run.json with another SHA-256, or no longer a regular file).
std::vector<std::string> changed_since(const fs::path& target, const std::map<std::string, std::string>& manifest) {
  std::vector<std::string> changed;
  for (const auto& [rel, sum] : manifest) {
    const fs::path p = target / rel;
    if (!exists_no_follow(p)) continue;  // removed: nothing of the user's to lose
    if (!unchanged(p, sum)) changed.push_back(rel);
  }
  return changed;
}

[[noreturn]] void refuse_changed(const fs::path& target, const std::vector<std::string>& changed) {
  throw OutputRefused("--out " + target.string() + ": " + name_list(changed) +
                      (changed.size() == 1 ? " was" : " were") +
                      " written by keyhole and changed since; refusing to replace " +
                      (changed.size() == 1 ? "it" : "them") + ": move " + (changed.size() == 1 ? "it" : "them") +
                      " elsewhere, or choose another folder");
}

}  // namespace

std::string marker_json() {
  nlohmann::ordered_json j;
  j["format"] = kMarkerFormat;
  j["writer"] = "keyhole run";
  return j.dump(2) + "\n";
}

bool has_marker(const fs::path& dir) {
  const fs::path m = dir / kMarkerName;
  struct stat st;
  if (lstat(m.c_str(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > 4096) return false;
  std::ifstream f(m);
  std::stringstream ss;
  ss << f.rdbuf();
  const auto j = nlohmann::json::parse(ss.str(), nullptr, false);
  return j.is_object() && j.contains("format") && j["format"].is_number_integer() &&
         j.contains("writer") && j["writer"].is_string() &&
         j["writer"].get<std::string>().rfind("keyhole", 0) == 0;
}

bool has_run_record(const fs::path& dir) {
  const fs::path m = dir / kRunRecordName;
  struct stat st;
  if (lstat(m.c_str(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > kMaxRunRecordBytes) return false;
  std::ifstream f(m);
  std::stringstream ss;
  ss << f.rdbuf();
  const auto j = nlohmann::json::parse(ss.str(), nullptr, false);
  return j.is_object() && j.contains("format") && j["format"].is_number_integer() &&
         j.contains("keyhole") && j["keyhole"].is_object() && j["keyhole"].contains("version");
}

bool is_keyhole_output(const fs::path& dir) { return has_run_record(dir) || has_marker(dir); }

fs::path output_target(const std::string& out) {
  if (out.empty()) throw OutputRefused("--out: empty path");
  fs::path p = fs::absolute(fs::path(out)).lexically_normal();
  std::string s = p.string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  p = s;
  const std::string name = p.filename().string();
  if (name.empty() || name == "." || name == ".." || p == p.root_path())
    throw OutputRefused("--out '" + out + "': names no folder that could be replaced");
  // the staging folder beside it adds up to 64 bytes to the name (NAME_MAX is 255)
  if (name.size() > 191)
    throw OutputRefused("--out: the folder name is " + std::to_string(name.size()) +
                        " bytes long, at most 191 are allowed");
  return p;
}

void check_target(const fs::path& target) {
  struct stat st;
  if (lstat(target.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw OutputRefused("--out " + target.string() + ": " + std::strerror(errno));
  }
  if (S_ISLNK(st.st_mode))
    throw OutputRefused("--out " + target.string() +
                        " is a symbolic link; refusing to replace it (give the folder itself)");
  if (!S_ISDIR(st.st_mode))
    throw OutputRefused("--out " + target.string() + " exists and is not a folder; refusing to replace it");
  if (!is_keyhole_output(target) && !is_empty_dir(target))
    throw OutputRefused("--out " + target.string() + " holds files that keyhole did not write (no " +
                        kRunRecordName + "); refusing to replace it: choose another folder or remove it");
}

FaultPoint FaultPoint::from_env() {
  FaultPoint f;
  if (const char* k = std::getenv("KEYHOLE_TEST_FAULT_AT")) f.at_ = std::strtoll(k, nullptr, 10);
  if (const char* x = std::getenv("KEYHOLE_TEST_NO_EXCHANGE")) f.no_exchange_ = std::string(x) == "1";
  return f;
}

void FaultPoint::op() {
  if (at_ > 0 && n_.fetch_add(1) + 1 == at_) {
    const char msg[] = "keyhole: test fault: stopped before an output operation\n";
    [[maybe_unused]] const auto w = write(STDERR_FILENO, msg, sizeof msg - 1);
    _exit(kFaultExit);
  }
}

// ---- FileWriter --------------------------------------------------------------------

FileWriter::FileWriter(const fs::path& path, FaultPoint& faults) : path_(path), faults_(faults) {
  fd_ = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw sys_error("cannot create", path);
  buf_.reserve(1 << 18);
}

FileWriter::~FileWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void FileWriter::append(std::string_view text) {
  buf_.append(text);
  if (buf_.size() >= (1u << 18)) flush();
}

void FileWriter::flush() {
  std::size_t done = 0;
  while (done < buf_.size()) {
    faults_.op();
    const ssize_t n = ::write(fd_, buf_.data() + done, buf_.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw sys_error("cannot write", path_);
    }
    done += static_cast<std::size_t>(n);
  }
  buf_.clear();
}

void FileWriter::close() {
  if (fd_ < 0) return;
  flush();
  const int rc = ::close(fd_);
  fd_ = -1;
  if (rc != 0) throw sys_error("cannot write", path_);
}

// ---- Staging -----------------------------------------------------------------------

Staging::Staging(const fs::path& target)
    : target_(target), parent_(target.parent_path()), faults_(FaultPoint::from_env()) {
  check_target(target_);
  // before the trials run: a file of the previous output that the user edited
  if (const auto changed = changed_since(target_, manifest_of(target_)); !changed.empty())
    refuse_changed(target_, changed);
  const std::string name = target_.filename().string();
  const std::string self = std::to_string(getpid());
  own_ = self + "." + start_time(self);
  std::error_code ec;
  fs::create_directories(parent_, ec);
  if (ec) throw OutputRefused("--out " + target_.string() + ": cannot create " + parent_.string() + ": " + ec.message());

  // leftovers of dead processes: only folders named as ours and holding the marker
  // (or empty), never a live process's staging
  std::vector<fs::path> stale, set_aside;
  for (const auto& e : fs::directory_iterator(parent_, ec)) {
    Leftover l;
    const fs::path p = e.path();
    if (!parse_leftover(p.filename().string(), name, l) || !is_real_dir(p)) continue;
    if (start_time(l.pid) == l.start) continue;  // its writer still runs
    if (!has_marker(p) && !is_empty_dir(p) && !(l.kind == "staging" && only_marker(p))) continue;
    (l.kind == "old" && has_marker(p) ? set_aside : stale).push_back(p);
  }
  std::sort(set_aside.begin(), set_aside.end());
  struct stat st;
  if (!set_aside.empty() && lstat(target_.c_str(), &st) != 0 && errno == ENOENT) {
    // the fallback swap stopped between its renames: the old output comes back
    fs::rename(set_aside.front(), target_, ec);
    if (ec) throw std::runtime_error("cannot restore " + target_.string() + " from " + set_aside.front().string() + ": " + ec.message());
    set_aside.erase(set_aside.begin());
  }
  for (const auto& p : set_aside) stale.push_back(p);
  for (const auto& p : stale) fs::remove_all(p, ec);

  dir_ = parent_ / ("." + name + ".keyhole-staging." + own_ + "." + random_hex());
  if (mkdir(dir_.c_str(), 0755) != 0) throw sys_error("cannot create", dir_);
  try {
    write_file(kMarkerName, marker_json());
  } catch (...) {
    discard();
    throw;
  }
}

Staging::~Staging() { discard(); }

void Staging::discard() {
  if (done_) return;
  done_ = true;
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

void Staging::write_file(const fs::path& rel, std::string_view text) {
  FileWriter w(dir_ / rel, faults_);
  w.append(text);
  w.close();
}

void Staging::carry_user_files() {
  struct stat st;
  if (lstat(target_.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return;
  const std::map<std::string, std::string> manifest = manifest_of(target_);
  // an output of a keyhole that wrote no run.json (the marker alone): what this run
  // writes again is taken for that older output's, the rest is kept
  const bool legacy = !has_run_record(target_);
  if (const auto changed = changed_since(target_, manifest); !changed.empty()) refuse_changed(target_, changed);
  // folders that hold a file keyhole wrote: keyhole's, made again by this run if it needs them
  std::set<std::string> keyhole_dirs;
  for (const auto& [rel, sum] : manifest)
    for (std::size_t slash = rel.find('/'); slash != std::string::npos; slash = rel.find('/', slash + 1))
      keyhole_dirs.insert(rel.substr(0, slash));
  std::vector<std::string> clashes;
  std::vector<std::pair<std::string, bool>> keep;  // relative path, is a folder
  std::vector<std::string> pending{""};
  while (!pending.empty()) {
    const std::string rel = std::move(pending.back());
    pending.pop_back();
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(target_ / rel, ec)) {
      const std::string name = e.path().filename().string();
      const std::string r = rel.empty() ? name : rel + "/" + name;
      struct stat es;
      if (lstat(e.path().c_str(), &es) != 0) continue;  // gone meanwhile
      if (S_ISDIR(es.st_mode)) {
        struct stat ns;
        if (lstat((dir_ / r).c_str(), &ns) == 0 && !S_ISDIR(ns.st_mode)) {
          clashes.push_back(r + "/");
          continue;
        }
        if (!keyhole_dirs.count(r)) keep.emplace_back(r, true);
        pending.push_back(r);
        continue;
      }
      if (rel.empty() && (name == kRunRecordName || name == kMarkerName)) continue;
      if (manifest.count(r)) continue;  // keyhole's, unchanged (checked above)
      if (exists_no_follow(dir_ / r)) {
        if (!legacy) clashes.push_back(r);
        continue;
      }
      keep.emplace_back(r, false);
    }
    if (ec) throw OutputRefused("--out " + target_.string() + ": cannot read " + (target_ / rel).string() + ": " + ec.message());
  }
  if (!clashes.empty())
    throw OutputRefused("--out " + target_.string() + " holds " + name_list(clashes) +
                        ", which keyhole did not write and this run would write; refusing to replace " +
                        (clashes.size() == 1 ? "it" : "them") + ": move " + (clashes.size() == 1 ? "it" : "them") +
                        " elsewhere, or choose another folder");
  // folders first (parents before children: the walk found them in that order)
  std::sort(keep.begin(), keep.end());
  for (const auto& [r, is_dir] : keep) {
    const fs::path to = dir_ / r;
    std::error_code ec;
    fs::create_directories(is_dir ? to : to.parent_path(), ec);
    if (ec) throw OutputRefused("--out " + target_.string() + ": cannot keep " + r + ": " + ec.message());
    if (is_dir) {
      struct stat ds;
      if (lstat((target_ / r).c_str(), &ds) == 0) chmod(to.c_str(), ds.st_mode & 07777);
      continue;
    }
    // a second name for the same file: the original stays where it is until the swap,
    // so a crash at any point loses nothing
    faults_.op();
    if (linkat(AT_FDCWD, (target_ / r).c_str(), AT_FDCWD, to.c_str(), 0) != 0) {
      const int err = errno;
      if (err == ENOENT) continue;  // removed meanwhile
      throw OutputRefused("--out " + target_.string() + ": cannot keep " + r + " (a hard link into the new output: " +
                          std::strerror(err) + "); move it elsewhere, or choose another folder");
    }
  }
}

void Staging::commit() {
  if (done_) throw std::runtime_error("staging folder " + dir_.string() + " is gone");
  check_target(target_);  // another's folder that appeared meanwhile is not walked
  carry_user_files();
  // everything on disk before the rename makes it visible
  std::vector<fs::path> dirs;
  for (const auto& e : fs::recursive_directory_iterator(dir_)) {
    if (!e.is_symlink() && e.is_directory()) dirs.push_back(e.path());
  }
  std::sort(dirs.begin(), dirs.end(), std::greater<>());  // deepest first
  // every file at once: one syncfs (a merge writes thousands of files, and an fsync
  // each costs a disk flush each); then the folders, deepest first
  {
    const int fd = open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) throw sys_error("cannot open", dir_);
    faults_.op();
    const int rc = syncfs(fd);
    const int err = errno;
    close(fd);
    if (rc != 0) throw sys_error("cannot sync the file system of", dir_, err);
  }
  for (const auto& d : dirs) fsync_path(d, true, faults_);
  fsync_path(dir_, true, faults_);

  // something may have appeared at the target meanwhile: fail, deleting nothing
  check_target(target_);
  struct stat st;
  const bool exists = lstat(target_.c_str(), &st) == 0;
  if (!exists) {
    try {
      rename_counted(dir_, target_, RENAME_NOREPLACE, faults_);
    } catch (const std::system_error& e) {
      if (e.code().value() == EEXIST)
        throw OutputRefused("--out " + target_.string() + " appeared while the run was writing; nothing replaced");
      if (e.code().value() != EINVAL && e.code().value() != ENOSYS) throw;
      swap_fallback(false);
      return;
    }
    fsync_path(parent_, true, faults_);
    done_ = true;
    return;
  }
  if (faults_.no_exchange()) {
    swap_fallback(true);
    return;
  }
  swap_exchange();
}

void Staging::swap_exchange() {
  try {
    rename_counted(dir_, target_, RENAME_EXCHANGE, faults_);
  } catch (const std::system_error& e) {
    if (e.code().value() != EINVAL && e.code().value() != ENOSYS) throw;
    swap_fallback(true);
    return;
  }
  // dir_ now holds what the target held: delete it only if keyhole wrote it
  if (!is_keyhole_output(dir_) && !is_empty_dir(dir_)) {
    std::error_code ec;
    if (renameat2(AT_FDCWD, dir_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
      done_ = true;  // keep both: the other files now lie at dir_
      throw OutputRefused("--out " + target_.string() + " was replaced by other files during the run; they are at " +
                          dir_.string());
    }
    throw OutputRefused("--out " + target_.string() + " was replaced by other files during the run; nothing replaced");
  }
  fsync_path(parent_, true, faults_);
  discard();  // the old output
  done_ = true;
}

void Staging::swap_fallback(bool target_exists) {
  // 1. the old output aside, 2. the new one in, 3. the old one removed. A crash after 1
  // leaves no target but the set-aside old output, which the next run puts back.
  const fs::path aside = parent_ / ("." + target_.filename().string() + ".keyhole-old." + own_ + "." + random_hex());
  if (target_exists) {
    rename_counted(target_, aside, RENAME_NOREPLACE, faults_);
    fsync_path(parent_, true, faults_);
  }
  try {
    faults_.op();
    if (renameat2(AT_FDCWD, dir_.c_str(), AT_FDCWD, target_.c_str(), RENAME_NOREPLACE) != 0) {
      const int err = errno;
      // without RENAME_NOREPLACE: the target was checked absent just above
      if ((err != EINVAL && err != ENOSYS) || std::rename(dir_.c_str(), target_.c_str()) != 0)
        throw std::system_error(err, std::generic_category(), "cannot rename " + dir_.string() + " to " + target_.string());
    }
  } catch (...) {
    std::error_code ec;
    if (target_exists) fs::rename(aside, target_, ec);
    throw;
  }
  done_ = true;
  fsync_path(parent_, true, faults_);
  std::error_code ec;
  if (target_exists) fs::remove_all(aside, ec);
}

}  // namespace keyhole::io
