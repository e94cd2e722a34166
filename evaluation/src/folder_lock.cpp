// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/folder_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::evaluation {

namespace fs = std::filesystem;

namespace {

// flock(2) without waiting, retried on EINTR: 0, or the errno (EWOULDBLOCK: another holder).
int tryLock(int fd) {
  int status = 0;
  while ((status = ::flock(fd, LOCK_EX | LOCK_NB)) != 0 && errno == EINTR) {
  }
  return status == 0 ? 0 : errno;
}

// The pid the holder wrote into `file`, or "unknown" (no file, or not a pid). Opened without
// blocking: the file may be a FIFO planted in the folder.
std::string holderPid(const std::string& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return "unknown";
  char buffer[32] = {};
  const ssize_t n = ::pread(fd, buffer, sizeof(buffer) - 1, 0);
  ::close(fd);
  std::string holder = n > 0 ? std::string(buffer, static_cast<size_t>(n)) : "";
  while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
  return holder.empty() || holder.find_first_not_of("0123456789") != std::string::npos ? "unknown" : holder;
}

[[noreturn]] void throwTaken(const std::string& folder, const std::string& file) {
  throw InvalidArgument(folder + ": another aonav (pid " + holderPid(file) + ") is writing to this folder (it holds " +
                        file + "); wait for it to finish or give another --out");
}

}  // namespace

FolderLock::FolderLock(const std::string& folder) : file_((fs::path(folder) / ".aonav.lock").string()) {
  createFolders(folder);
  // The lock is held on the folder itself: the lock file can be deleted while it is held, and a
  // second run would then lock a new one (issue 27). The lock file stays, locked too, for the pid
  // and for older aonav builds; on a file system that cannot lock a folder (some NFS mounts) it is
  // the only lock.
  folder_fd_ = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (folder_fd_ < 0) throw InvalidArgument(folder + ": cannot open the output folder to lock it: " + std::strerror(errno));
  const int folder_error = tryLock(folder_fd_);
  if (folder_error == EWOULDBLOCK) {
    release();
    throwTaken(folder, file_);
  }
  if (folder_error != 0) {
    ::close(folder_fd_);
    folder_fd_ = -1;
  }
  fd_ = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    const int error = errno;
    release();
    throw InvalidArgument(file_ + ": cannot open the folder's lock file: " + std::strerror(error));
  }
  const int error = tryLock(fd_);
  if (error == EWOULDBLOCK) {
    release();
    throwTaken(folder, file_);
  }
  if (error != 0) {
    release();
    throw InvalidArgument(file_ + ": cannot lock the folder: " + std::strerror(error));
  }
  // The holder's pid, for the message of the next run that finds the folder taken.
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int write_error = errno;
    release();
    throw InvalidArgument(file_ + ": cannot write the lock file: " + std::strerror(write_error));
  }
}

void FolderLock::release() {
  // The kernel drops each lock with the last descriptor of its open file.
  if (fd_ >= 0) ::close(fd_);
  if (folder_fd_ >= 0) ::close(folder_fd_);
  fd_ = folder_fd_ = -1;
}

FolderLock::~FolderLock() { release(); }

}  // namespace aonav::evaluation
