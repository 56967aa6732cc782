// Shared by the rostest and tool tests: running a command, the pid of a running ROS node, and the
// bytes of a file a tool wrote.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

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
