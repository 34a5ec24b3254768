// The driver over Modbus RTU: a socat pseudo-terminal pair, with plain libmodbus as the RTU
// server on the other end (the simulator's server speaks TCP only).
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "hb/modbus/coil_controller.hpp"
#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"
#include "sim_fixture.hpp"

extern char** environ;

namespace hb::modbus {
namespace {

namespace fs = std::filesystem;

class RtuTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::system("command -v socat >/dev/null 2>&1") != 0)
      FAIL() << "socat is missing: install the Debian package socat (scripts/setup.sh does)";
    dir_ = fs::temp_directory_path() / ("hb-rtu-" + std::to_string(getpid()));
    fs::create_directories(dir_);
    host_ = (dir_ / "host").string();
    device_ = (dir_ / "device").string();
    const std::string a = "pty,raw,echo=0,link=" + host_;
    const std::string b = "pty,raw,echo=0,link=" + device_;
    char* argv[] = {const_cast<char*>("socat"), const_cast<char*>(a.c_str()),
                    const_cast<char*>(b.c_str()), nullptr};
    ASSERT_EQ(posix_spawnp(&socat_, "socat", nullptr, nullptr, argv, environ), 0);
    ASSERT_TRUE(testing::wait_until(
        *clock_, [&] { return fs::exists(host_) && fs::exists(device_); }, 3.0));

    map_ = modbus_mapping_new(kCoilEnd, kDiscreteInputEnd, kHoldingEnd, kInputEnd);
    map_->tab_input_registers[addr(Input::protocol_version)] = 0x0100;
    const auto model = pack_string16("RTU-BENCH", kStringRegisters);
    std::copy(model.begin(), model.end(), map_->tab_input_registers + addr(Input::model));
    const auto field = pack_vec3_float32({10.0, -20.0, 30.5});
    std::copy(field.begin(), field.end(), map_->tab_input_registers + addr(Input::field_nT));
    map_->tab_registers[addr(Holding::field_limit_nT)] = 0x47C3;  // 100000.0f
    map_->tab_registers[addr(Holding::field_limit_nT) + 1] = 0x5000;
    server_ = modbus_new_rtu(device_.c_str(), 19200, 'N', 8, 1);
    modbus_set_slave(server_, 1);
    ASSERT_EQ(modbus_connect(server_), 0) << modbus_strerror(errno);
    // A bounded wait for each request, so the loop sees stop_ promptly.
    modbus_set_indication_timeout(server_, 0, 50'000);
    modbus_set_byte_timeout(server_, 0, 50'000);
    thread_ = std::thread([this] {
      std::uint8_t req[MODBUS_RTU_MAX_ADU_LENGTH];
      while (!stop_) {
        const int n = modbus_receive(server_, req);
        if (n > 0) modbus_reply(server_, req, n, map_);
      }
    });
  }

  void TearDown() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (server_ != nullptr) {
      modbus_close(server_);
      modbus_free(server_);
    }
    if (map_ != nullptr) modbus_mapping_free(map_);
    if (socat_ > 0) {
      kill(socat_, SIGTERM);
      waitpid(socat_, nullptr, 0);
    }
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  std::unique_ptr<instruments::Clock> clock_ = instruments::make_real_clock();
  fs::path dir_;
  std::string host_, device_;
  pid_t socat_ = 0;
  modbus_t* server_ = nullptr;
  modbus_mapping_t* map_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

TEST_F(RtuTest, DriverSpeaksTheMapOverASerialLine) {
  const auto endpoint = parse_endpoint_uri("modbus-rtu://" + host_ + "?baud=19200&unit=1");
  ModbusCoilController coil(endpoint, *clock_);
  const auto id = coil.identify();
  EXPECT_EQ(id.model, "RTU-BENCH");
  EXPECT_EQ(id.firmware, "protocol 1.0");
  coil.set_field({1.0, -2.5, 100000.0});
  // Read back over the line: the server thread owns the mapping.
  EXPECT_EQ(coil.connection()->read_holding_registers("check", 0, 6),
            (std::vector<std::uint16_t>{0x3F80, 0x0000, 0xC020, 0x0000, 0x47C3, 0x5000}));
  EXPECT_EQ(coil.read_field(), (instruments::Vec3{10.0, -20.0, 30.5}));
}

TEST_F(RtuTest, AnotherUnitIdTimesOutAsATransientError) {
  ModbusCoilController coil(RtuEndpoint{host_, 19200, 'N', 8, 1, 2}, *clock_,
                            ConnectionOptions{std::chrono::milliseconds{100}, 1});
  const double t0 = clock_->now_s();
  try {
    coil.read_field();
    ADD_FAILURE() << "unit 2 answered";
  } catch (const ModbusError& e) {
    EXPECT_TRUE(e.transient());
    EXPECT_EQ(e.error_number(), ETIMEDOUT) << e.what();
    EXPECT_NE(std::string(e.what()).find("FC04 read IR 0-5"), std::string::npos) << e.what();
  }
  EXPECT_LT(clock_->now_s() - t0, 1.0);
}

}  // namespace
}  // namespace hb::modbus
