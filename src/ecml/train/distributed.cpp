#include "ecml/train/distributed.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "ecml/core/error.h"

namespace ecml::train {
namespace {

int EnvInt(const char* name, int fallback, int min, int max) {
  const char* value = std::getenv(name);
  if (value == nullptr || *value == '\0') return fallback;
  char* end = nullptr;
  const long v = std::strtol(value, &end, 10);
  if (*end != '\0' || v < min || v > max)
    Fail("environment variable ", name, "=", value, ": expected a whole number in [", min, ", ", max, "]");
  return static_cast<int>(v);
}

bool Loopback(const std::string& host) { return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1"; }

std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(seconds * 1000.0));
}

}  // namespace

DistOptions DistOptionsFromEnvironment(const DistOptions& defaults) {
  DistOptions o = defaults;
  o.world_size = EnvInt("WORLD_SIZE", o.world_size, 1, 1 << 16);
  o.rank = EnvInt("RANK", o.rank, 0, 1 << 16);
  o.local_rank = EnvInt("LOCAL_RANK", o.local_rank, 0, 1 << 16);
  o.master_port = EnvInt("MASTER_PORT", o.master_port, 1, 65535);
  if (const char* addr = std::getenv("MASTER_ADDR"); addr != nullptr && *addr != '\0') o.master_addr = addr;
  return o;
}

void ValidateDistOptions(const DistOptions& o) {
  if (o.world_size < 1) Fail("distributed training: world size ", o.world_size, " (`world_size`, else $WORLD_SIZE) must be >= 1");
  if (o.rank < 0 || o.rank >= o.world_size)
    Fail("distributed training: rank ", o.rank, " (`rank`, else $RANK) must be in [0, ", o.world_size - 1,
         "] for a world size of ", o.world_size);
  if (o.local_rank < 0) Fail("distributed training: local rank ", o.local_rank, " must be >= 0");
  if (o.master_port < 1 || o.master_port > 65535)
    Fail("distributed training: master port ", o.master_port, " (`master_port`, else $MASTER_PORT) must be in [1, 65535]");
  if (o.master_addr.empty()) Fail("distributed training: no master address (`master_addr`, else $MASTER_ADDR)");
  if (!(o.timeout_s > 0) || o.timeout_s > 86400)
    Fail("distributed training: timeout ", o.timeout_s, " s (`timeout_s`) must be in (0, 86400]");
}

int FreeTcpPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) Fail("cannot open a socket to find a free port");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  const bool ok = bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
                  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  close(fd);
  if (!ok) Fail("cannot bind a socket on 127.0.0.1 to find a free port");
  return ntohs(addr.sin_port);
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

void ProcessGroup::Rethrow(const char* operation, const std::exception& e) const {
  const c10::Error* c10 = dynamic_cast<const c10::Error*>(&e);
  Fail("distributed training, rank ", options_.rank, " of ", options_.world_size, ": ", operation, " failed: ",
       c10 != nullptr ? c10->what_without_backtrace() : e.what(), " (another rank stopped, or the network to ",
       options_.master_addr, ":", options_.master_port, " failed; timeout ", options_.timeout_s, " s)");
}

ProcessGroup::ProcessGroup(const DistOptions& options) : options_(options), impl_(std::make_unique<Impl>()) {
  ValidateDistOptions(options_);
  try {
    c10d::TCPStoreOptions store_options;
    store_options.port = static_cast<std::uint16_t>(options_.master_port);
    store_options.isServer = options_.rank == 0;
    store_options.numWorkers = static_cast<std::size_t>(options_.world_size);
    store_options.waitWorkers = true;
    store_options.timeout = Millis(options_.timeout_s);
    impl_->store = c10::make_intrusive<c10d::TCPStore>(options_.master_addr, store_options);
    auto gloo = c10d::ProcessGroupGloo::Options::create(Millis(options_.timeout_s));
    // Gloo's own sockets: the interface GLOO_SOCKET_IFNAME names (as torchrun), loopback for a
    // local group, else the address this host's name resolves to.
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname != nullptr && *ifname != '\0')
      gloo->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    else if (Loopback(options_.master_addr))
      gloo->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    else
      gloo->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, options_.rank, options_.world_size, gloo);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    Rethrow("the rendezvous (every rank must start with the same MASTER_ADDR, MASTER_PORT and WORLD_SIZE)", e);
  }
}

ProcessGroup::~ProcessGroup() = default;

std::string ProcessGroup::ShareFromRoot(const std::string& key, const std::string& bytes) {
  const std::string full = "ecml/share/" + key;
  try {
    if (root()) {
      impl_->store->set(full, std::vector<std::uint8_t>(bytes.begin(), bytes.end()));
      WaitForRoot("share/" + key + "/set");
      return bytes;
    }
    WaitForRoot("share/" + key + "/set");  // rank 0 may compute for long before it shares
    const std::vector<std::uint8_t> value = impl_->store->get(full);
    return std::string(value.begin(), value.end());
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    Rethrow(("sharing " + key + " from rank 0").c_str(), e);
  }
}

void ProcessGroup::WaitForRoot(const std::string& key) {
  const std::string full = "ecml/ready/" + key;
  try {
    if (root()) {
      impl_->store->set(full, std::vector<std::uint8_t>{1});
      return;
    }
    // Each check is one request bounded by the store's timeout, so a silent network fails it.
    while (!impl_->store->check({full})) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } catch (const std::exception& e) {
    Rethrow(("waiting for rank 0 (" + key + ")").c_str(), e);
  }
}

void ProcessGroup::Broadcast(std::vector<torch::Tensor> tensors) {
  try {
    for (torch::Tensor& t : tensors) {
      std::vector<at::Tensor> one{t.detach().contiguous()};
      impl_->group->broadcast(one)->wait();
      if (!root()) t.detach().copy_(one[0]);
    }
  } catch (const std::exception& e) {
    Rethrow("broadcast of rank 0's weights", e);
  }
}

void ProcessGroup::AllReduceSum(std::vector<torch::Tensor> tensors, std::int64_t bucket_bytes) {
  try {
    struct Bucket {
      std::vector<std::size_t> members;
      std::vector<at::Tensor> flat;
      c10::intrusive_ptr<c10d::Work> work;
    };
    std::vector<Bucket> buckets;
    std::int64_t filled = 0;
    for (std::size_t i = 0; i < tensors.size(); ++i) {
      const std::int64_t bytes = tensors[i].numel() * static_cast<std::int64_t>(tensors[i].element_size());
      const bool same_kind = !buckets.empty() && !buckets.back().members.empty() &&
                             tensors[buckets.back().members.front()].scalar_type() == tensors[i].scalar_type();
      if (buckets.empty() || !same_kind || filled + bytes > bucket_bytes) {
        buckets.emplace_back();
        filled = 0;
      }
      buckets.back().members.push_back(i);
      filled += bytes;
    }
    for (Bucket& b : buckets) {
      std::vector<at::Tensor> parts;
      for (std::size_t i : b.members) parts.push_back(tensors[i].detach().reshape({-1}));
      b.flat = {torch::cat(parts)};
      b.work = impl_->group->allreduce(b.flat);  // all in flight before the first wait
    }
    for (Bucket& b : buckets) {
      b.work->wait();
      std::int64_t offset = 0;
      for (std::size_t i : b.members) {
        torch::Tensor t = tensors[i].detach();
        t.copy_(b.flat[0].slice(0, offset, offset + t.numel()).view(t.sizes()));
        offset += t.numel();
      }
    }
  } catch (const std::exception& e) {
    Rethrow("all-reduce", e);
  }
}

}  // namespace ecml::train
