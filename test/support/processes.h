// Shared by the rostest and tool tests: running a command (timed line by line, or in the
// background), a master of a test's own, a fresh folder, the pid of a running ROS node, and the
// bytes of a file a tool wrote.
#pragma once

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <ros/ros.h>
#include <xmlrpcpp/XmlRpc.h>

namespace scanner {
namespace test_support {

// The whole content of a file ("" when it cannot be read).
inline std::string fileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs a shell command; returns its exit status (-1 when it did not exit) and, in *out, what it
// printed on stdout and stderr.
inline int run(const std::string& command, std::string* out) {
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  out->clear();
  while (fgets(buf, sizeof(buf), p)) *out += buf;
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A folder of its own for one run of a test, under $TMPDIR (or /tmp): nothing an earlier run left
// can be mistaken for this run's output.
inline std::string freshFolder(const std::string& name) {
  std::string path = (std::filesystem::temp_directory_path() / (name + "_XXXXXX")).string();
  if (!mkdtemp(&path[0])) return "";
  return path;
}

// Removes what a test run wrote, once it passed: a folder of its own (freshFolder), or the files
// whose names start with `stem` in its folder (a rostest's anonymous output: stem.ply, stem.pcd,
// stem.frames.csv, stem.ply.bag, stem_offline.ply ...). A failed run keeps them to look at. The
// tests run again and again on one machine: each run's scans and bags would pile up in /tmp.
inline void removeUnlessFailed(const std::string& folder, bool failed) {
  std::error_code ignored;
  if (!failed && !folder.empty()) std::filesystem::remove_all(folder, ignored);
}
inline void removeFilesStartingWith(const std::string& stem, bool failed) {
  if (failed || stem.empty()) return;
  const std::filesystem::path p(stem);
  const std::string name = p.filename().string();
  std::error_code ignored;
  for (const auto& entry : std::filesystem::directory_iterator(p.parent_path(), ignored)) {
    if (entry.path().filename().string().rfind(name, 0) == 0) {
      std::filesystem::remove_all(entry.path(), ignored);
    }
  }
}

// A TCP port nothing listens on now (the kernel's choice), for a master of a test's own.
inline int freePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = -1;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  close(fd);
  return port;
}

// A command's run: what it printed, line by line with the wall time each line came at (seconds
// from the start), its exit status (-1 when it did not exit) and how long it took.
struct TimedRun {
  std::vector<std::pair<double, std::string>> lines;
  int status = -1;
  double seconds = 0.0;
  std::string text() const {
    std::string out;
    for (const auto& l : lines) out += l.second;
    return out;
  }
  // The time of the first line holding `what`; -1 when none does.
  double timeOf(const std::string& what) const {
    for (const auto& l : lines) {
      if (l.second.find(what) != std::string::npos) return l.first;
    }
    return -1.0;
  }
  // The last `chars` characters, for failure messages.
  std::string tail(size_t chars = 4000) const {
    const std::string t = text();
    return t.substr(t.size() > chars ? t.size() - chars : 0);
  }
};

inline TimedRun runTimed(const std::string& command) {
  TimedRun r;
  const auto t0 = std::chrono::steady_clock::now();
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[8192];
  while (fgets(buf, sizeof(buf), p)) {
    r.lines.emplace_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), buf);
  }
  const int status = pclose(p);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// A shell command started in the background, in a process group of its own; stop() (or the
// destructor) sends the group SIGINT, then SIGKILL after `grace_s`, and returns its exit status.
class Background {
 public:
  explicit Background(const std::string& command) {
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    if (pid_ > 0) setpgid(pid_, pid_);
  }
  ~Background() { stop(); }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;

  int stop(double grace_s = 10.0) {
    if (pid_ <= 0) return status_;
    kill(-pid_, SIGINT);
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(grace_s));
    int status = 0;
    while (waitpid(pid_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        kill(-pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill(-pid_, SIGKILL);  // whatever of the group is left
    pid_ = -1;
    status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return status_;
  }
  int pid() const { return pid_; }

 private:
  int pid_ = -1;
  int status_ = -1;
};

// The pid of a running node, asked from the node itself (every ROS node answers getPid over
// XML-RPC); -1 when the master does not know it.
inline int pidOf(const std::string& node) {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = node;
  if (!ros::master::execute("lookupNode", args, result, payload, true)) return -1;
  const std::string uri = payload;
  const size_t host_at = uri.find("://") + 3, port_at = uri.rfind(':');
  XmlRpc::XmlRpcClient client(uri.substr(host_at, port_at - host_at).c_str(),
                              std::stoi(uri.substr(port_at + 1)), "/");
  XmlRpc::XmlRpcValue a, r;
  a[0] = ros::this_node::getName();
  if (!client.execute("getPid", a, r) || r.size() < 3) return -1;
  return static_cast<int>(r[2]);
}

}  // namespace test_support
}  // namespace scanner
