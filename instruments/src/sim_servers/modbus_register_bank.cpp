#include "modbus_register_bank.hpp"

#include <algorithm>
#include <cerrno>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "hb/modbus/packing.hpp"
#include "hb/modbus/register_map.hpp"

namespace hb::sim::detail {

using namespace hb::modbus;

namespace {

using Vec3 = instruments::Vec3;

constexpr int kUnitNone = 255;               // Modbus TCP: "unit id not used"
constexpr int kExceptionGatewayTarget = 11;  // 0x0B: no such unit behind this server

// Thrown while handling a request; becomes an exception reply.
struct Exception {
  int code;
};

bool holding_readable(int r) {
  return r >= 0 && r < kHoldingEnd && r != 15 && !(r >= 22 && r <= 31);
}
bool holding_writable(int r) {
  return holding_readable(r) && r != addr(Holding::field_limit_nT) &&
         r != addr(Holding::field_limit_nT) + 1;
}

// The Modbus data model limits: quantity outside them is exception 03 (Modbus application
// protocol v1.1b3, §6), checked before the address.
void check_quantity(int n, int max) {
  if (n < 1 || n > max) throw Exception{kExceptionIllegalValue};
}

void check_range(int a, int n, int end) {
  if (a < 0 || a + n > end) throw Exception{kExceptionIllegalAddress};
}

}  // namespace

ModbusRegisterBank::ModbusRegisterBank(CoilSystem& coils, int unit, int header)
    : coils_(coils),
      unit_(unit),
      header_(header),
      map_(modbus_mapping_new_start_address(0, kCoilEnd, 0, kDiscreteInputEnd, 0, kHoldingEnd, 0,
                                            kInputEnd)) {
  if (map_ == nullptr)
    throw std::system_error(errno, std::generic_category(), "ModbusServer: libmodbus mapping");
}

ModbusRegisterBank::~ModbusRegisterBank() { modbus_mapping_free(map_); }

int ModbusRegisterBank::answer(modbus_t* ctx, const std::uint8_t* req, int len) {
  const int unit_id = req[header_ - 1];
  if (unit_id != unit_ && unit_id != kUnitNone) {
    return modbus_reply_exception(ctx, req, kExceptionGatewayTarget);
  }
  try {
    dispatch(req);
  } catch (const Exception& e) {
    return modbus_reply_exception(ctx, req, static_cast<unsigned>(e.code));
  } catch (const sim::DeviceRefusal& e) {
    return modbus_reply_exception(ctx, req,
                                  e.kind() == sim::DeviceRefusal::Kind::illegal_value
                                      ? kExceptionIllegalValue
                                      : kExceptionDeviceFailure);
  }
  return modbus_reply(ctx, req, len, map_);
}

int ModbusRegisterBank::u16(const std::uint8_t* req, int at) const {
  return (req[header_ + at] << 8) | req[header_ + at + 1];
}

// Validates the request and carries out its effect on the device; for reads, fills `map`.
void ModbusRegisterBank::dispatch(const std::uint8_t* req) {
  const int function = req[header_];
  const int a = u16(req, 1);
  switch (function) {
    case MODBUS_FC_READ_COILS: {
      const int n = u16(req, 3);
      check_quantity(n, MODBUS_MAX_READ_BITS);
      check_range(a, n, kCoilEnd);
      map_->tab_bits[addr(Coil::dut_power)] = coils_.dut_power() ? 1 : 0;
      return;
    }
    case MODBUS_FC_READ_DISCRETE_INPUTS: {
      const int n = u16(req, 3);
      check_quantity(n, MODBUS_MAX_READ_BITS);
      check_range(a, n, kDiscreteInputEnd);
      map_->tab_input_bits[addr(DiscreteInput::interlock_closed)] = coils_.interlock_closed();
      map_->tab_input_bits[addr(DiscreteInput::estop_released)] = coils_.estop_released();
      return;
    }
    case MODBUS_FC_READ_HOLDING_REGISTERS: {
      const int n = u16(req, 3);
      check_quantity(n, MODBUS_MAX_READ_REGISTERS);
      for (int r = a; r < a + n; ++r) {
        if (!holding_readable(r)) throw Exception{kExceptionIllegalAddress};
      }
      fill_holding(a, n);
      return;
    }
    case MODBUS_FC_READ_INPUT_REGISTERS: {
      const int n = u16(req, 3);
      check_quantity(n, MODBUS_MAX_READ_REGISTERS);
      check_range(a, n, kInputEnd);
      fill_input(a, n);
      return;
    }
    case MODBUS_FC_WRITE_SINGLE_COIL: {
      const int v = u16(req, 3);
      if (v != 0xFF00 && v != 0x0000) throw Exception{kExceptionIllegalValue};
      check_range(a, 1, kCoilEnd);
      coils_.set_dut_power(v == 0xFF00);
      return;
    }
    case MODBUS_FC_WRITE_MULTIPLE_COILS: {
      const int n = u16(req, 3);
      check_quantity(n, MODBUS_MAX_WRITE_BITS);
      if (req[header_ + 5] != (n + 7) / 8) throw Exception{kExceptionIllegalValue};
      check_range(a, n, kCoilEnd);
      coils_.set_dut_power((req[header_ + 6] & 1u) != 0);
      return;
    }
    case MODBUS_FC_WRITE_SINGLE_REGISTER: {
      const std::uint16_t v = static_cast<std::uint16_t>(u16(req, 3));
      write_holding(a, std::span<const std::uint16_t>(&v, 1));
      return;
    }
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS: {
      const int n = u16(req, 3);
      check_quantity(n, MODBUS_MAX_WRITE_REGISTERS);
      if (req[header_ + 5] != 2 * n) throw Exception{kExceptionIllegalValue};
      std::vector<std::uint16_t> values(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i)
        values[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(u16(req, 6 + 2 * i));
      write_holding(a, values);
      return;
    }
    default:
      throw Exception{kExceptionIllegalFunction};
  }
}

// --- holding registers ---

void ModbusRegisterBank::put_holding(int at, std::span<const std::uint16_t> words) {
  std::copy(words.begin(), words.end(), map_->tab_registers + at);
}
void ModbusRegisterBank::put_input(int at, std::span<const std::uint16_t> words) {
  std::copy(words.begin(), words.end(), map_->tab_input_registers + at);
}

void ModbusRegisterBank::fill_holding(int a, int n) {
  const auto wants = [&](Holding r, int size) { return a < addr(r) + size && addr(r) < a + n; };
  if (wants(Holding::setpoint_nT, 6)) put_holding(0, pack_vec3_float32(coils_.setpoint_nT()));
  if (wants(Holding::control, 1)) map_->tab_registers[addr(Holding::control)] = coils_.control();
  if (wants(Holding::watchdog_ms, 1))
    map_->tab_registers[addr(Holding::watchdog_ms)] = coils_.watchdog_ms();
  if (wants(Holding::heartbeat, 1))
    map_->tab_registers[addr(Holding::heartbeat)] = coils_.heartbeat();
  if (wants(Holding::slew_nT_per_s, 2)) {
    put_holding(addr(Holding::slew_nT_per_s),
                pack_float32(static_cast<float>(coils_.slew_nT_per_s())));
  }
  if (wants(Holding::settle_tolerance_nT, 2)) {
    put_holding(addr(Holding::settle_tolerance_nT),
                pack_float32(static_cast<float>(coils_.settle_tolerance_nT())));
  }
  if (wants(Holding::field_limit_nT, 2)) {
    put_holding(addr(Holding::field_limit_nT),
                pack_float32(static_cast<float>(coils_.field_limit_nT())));
  }
  if (wants(Holding::current_setpoint_A, 6)) {
    put_holding(addr(Holding::current_setpoint_A), pack_vec3_float32(coils_.current_setpoint_A()));
  }
  if (wants(Holding::coil_constant_nT_per_A, 6)) {
    put_holding(addr(Holding::coil_constant_nT_per_A),
                pack_vec3_float32(coils_.coil_constant_nT_per_A()));
  }
  if (wants(Holding::current_limit_A, 6)) {
    put_holding(addr(Holding::current_limit_A), pack_vec3_float32(coils_.current_limit_A()));
  }
}

void ModbusRegisterBank::write_holding(int a, std::span<const std::uint16_t> values) {
  const int n = static_cast<int>(values.size());
  for (int r = a; r < a + n; ++r) {
    if (!holding_writable(r)) throw Exception{kExceptionIllegalAddress};
  }
  const auto touched = [&](int r) { return r >= a && r < a + n; };
  const auto word = [&](int r) { return values[static_cast<std::size_t>(r - a)]; };
  // The float at `at` with the written words overlaid on its current ones; nullopt if the
  // request does not touch it.
  const auto overlay = [&](int at, double current) -> std::optional<double> {
    if (!touched(at) && !touched(at + 1)) return std::nullopt;
    Words2 w = pack_float32(static_cast<float>(current));
    if (touched(at)) w[0] = word(at);
    if (touched(at + 1)) w[1] = word(at + 1);
    return unpack_float32(w[0], w[1]);
  };
  const auto overlay3 = [&](Holding block, Vec3 current) -> std::optional<Vec3> {
    bool any = false;
    for (int axis = 0; axis < 3; ++axis) {
      if (const auto v = overlay(addr(block) + 2 * axis, current[static_cast<std::size_t>(axis)])) {
        current[static_cast<std::size_t>(axis)] = *v;
        any = true;
      }
    }
    return any ? std::optional<Vec3>(current) : std::nullopt;
  };

  if (const auto v = overlay3(Holding::setpoint_nT, coils_.setpoint_nT()))
    coils_.set_setpoint_nT(*v);
  if (touched(addr(Holding::control))) coils_.write_control(word(addr(Holding::control)));
  if (touched(addr(Holding::watchdog_ms))) coils_.set_watchdog_ms(word(addr(Holding::watchdog_ms)));
  if (touched(addr(Holding::heartbeat))) coils_.write_heartbeat(word(addr(Holding::heartbeat)));
  if (const auto v = overlay(addr(Holding::slew_nT_per_s), coils_.slew_nT_per_s())) {
    coils_.set_slew_nT_per_s(*v);
  }
  if (const auto v = overlay(addr(Holding::settle_tolerance_nT), coils_.settle_tolerance_nT())) {
    coils_.set_settle_tolerance_nT(*v);
  }
  if (const auto v = overlay3(Holding::current_setpoint_A, coils_.current_setpoint_A())) {
    coils_.set_current_setpoint_A(*v);
  }
  if (const auto v = overlay3(Holding::coil_constant_nT_per_A, coils_.coil_constant_nT_per_A())) {
    coils_.set_coil_constant_nT_per_A(*v);
  }
  if (const auto v = overlay3(Holding::current_limit_A, coils_.current_limit_A())) {
    coils_.set_current_limit_A(*v);
  }
}

// --- input registers ---

void ModbusRegisterBank::fill_input(int a, int n) {
  const auto wants = [&](Input r, int size) { return a < addr(r) + size && addr(r) < a + n; };
  if (wants(Input::field_nT, 6))
    put_input(addr(Input::field_nT), pack_vec3_float32(coils_.readback_nT()));
  if (wants(Input::current_A, 6))
    put_input(addr(Input::current_A), pack_vec3_float32(coils_.current_A()));
  if (wants(Input::voltage_V, 6))
    put_input(addr(Input::voltage_V), pack_vec3_float32(coils_.voltage_V()));
  if (wants(Input::status, 1)) map_->tab_input_registers[addr(Input::status)] = coils_.status();
  if (wants(Input::faults, 1)) map_->tab_input_registers[addr(Input::faults)] = coils_.faults();
  if (wants(Input::server_heartbeat, 1)) {
    map_->tab_input_registers[addr(Input::server_heartbeat)] = coils_.server_heartbeat();
  }
  if (wants(Input::uptime_s, 2)) {
    const Words2 w = pack_uint32(coils_.uptime_s());
    std::copy(w.begin(), w.end(), map_->tab_input_registers + addr(Input::uptime_s));
  }
  if (wants(Input::protocol_version, 1)) {
    map_->tab_input_registers[addr(Input::protocol_version)] = sim::CoilSystem::kProtocolVersion;
  }
  const auto put_string = [&](Input r, const std::string& text) {
    const auto words =
        pack_string16(std::string_view(text).substr(0, 2 * kStringRegisters), kStringRegisters);
    std::copy(words.begin(), words.end(), map_->tab_input_registers + addr(r));
  };
  if (wants(Input::model, kStringRegisters)) put_string(Input::model, coils_.params().model);
  if (wants(Input::serial, kStringRegisters)) put_string(Input::serial, coils_.params().serial);
}

}  // namespace hb::sim::detail
