#pragma once
// The simulated controller's registers as the device's state: a request is checked against
// the map, carried out on the CoilSystem and answered, as the contract's map decisions say
// (modbus_server.hpp). The server around it owns the sockets and the fault schedule.
#include <modbus/modbus.h>

#include <cstdint>
#include <span>

#include "hb/sim/coil_system.hpp"

namespace hb::sim::detail {

class ModbusRegisterBank {
 public:
  // `header` is the ADU header length of the libmodbus context the requests come from.
  ModbusRegisterBank(CoilSystem& coils, int unit, int header);
  ~ModbusRegisterBank();
  ModbusRegisterBank(const ModbusRegisterBank&) = delete;
  ModbusRegisterBank& operator=(const ModbusRegisterBank&) = delete;

  // Answers one request received on `ctx`: the device's reply, or the exception the map or
  // the device gives. Returns libmodbus's result (< 0: the link failed).
  int answer(modbus_t* ctx, const std::uint8_t* req, int len);

 private:
  int u16(const std::uint8_t* req, int at) const;
  void dispatch(const std::uint8_t* req);
  void put_holding(int at, std::span<const std::uint16_t> words);
  void put_input(int at, std::span<const std::uint16_t> words);
  void fill_holding(int a, int n);
  void write_holding(int a, std::span<const std::uint16_t> values);
  void fill_input(int a, int n);

  CoilSystem& coils_;
  int unit_;
  int header_;
  modbus_mapping_t* map_;
};

}  // namespace hb::sim::detail
