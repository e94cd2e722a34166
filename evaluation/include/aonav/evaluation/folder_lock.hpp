// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

namespace aonav::evaluation {

/// An exclusive lock on an output folder, held while a run (or merge) writes into it: flock(2) on the
/// folder itself (so deleting a file cannot release it) and on `folder`/.aonav.lock, which holds the
/// holder's pid. The kernel releases both when the holder exits, even on kill -9, so a stale lock
/// file never blocks the next run.
class FolderLock {
 public:
  /// Creates `folder` when missing and takes its lock without waiting. @throws InvalidArgument naming
  /// the folder and the pid of the process holding it, or the lock file when it cannot be used.
  explicit FolderLock(const std::string& folder);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  void release();

  std::string file_;
  int fd_ = -1;         ///< .aonav.lock
  int folder_fd_ = -1;  ///< the folder; -1 where its file system cannot lock a folder
};

}  // namespace aonav::evaluation
