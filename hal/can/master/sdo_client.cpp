#include "hal/can/master/sdo_client.h"

#include <cstdio>

#include "hal/can/canopen/cob_id.h"

namespace torquelab::can::master {

using canopen::SdoOutcome;
using canopen::SdoRequest;
using canopen::SdoResult;

std::string describe_sdo_request(const SdoRequest& r, const std::string& purpose) {
  char buf[96];
  if (r.is_upload) {
    std::snprintf(buf, sizeof buf, "reading 0x%04X:%02X", r.index, r.subindex);
  } else if (r.data.bits < 0x10000) {
    std::snprintf(buf, sizeof buf, "writing 0x%04X:%02X = %u", r.index, r.subindex, r.data.bits);
  } else {
    std::snprintf(buf, sizeof buf, "writing 0x%04X:%02X = 0x%08X", r.index, r.subindex, r.data.bits);
  }
  std::string s = buf;
  if (!purpose.empty()) s += " (" + purpose + ")";
  return s;
}

std::string sdo_failure_message(const SdoRequest& r, const SdoResult& res, const std::string& purpose,
                                const can_frame& sent, const std::optional<can_frame>& reply) {
  if (res.ok()) return {};
  std::string m = "node " + std::to_string(r.node) + ": " + describe_sdo_request(r, purpose);
  char buf[64];
  switch (res.outcome) {
    case SdoOutcome::Aborted: {
      const char* text = canopen::sdo_abort_text(res.abort_code);
      std::snprintf(buf, sizeof buf, " refused: abort 0x%08X ", res.abort_code);
      m += buf;
      m += text ? text : "(not a CiA 301 abort code)";
      break;
    }
    case SdoOutcome::TimedOut: m += " timed out: " + res.error; break;
    default: m += " failed, malformed reply: " + res.error; break;
  }
  m += " [sent " + canopen::to_string(sent) + ", got " + (reply ? canopen::to_string(*reply) : std::string("nothing")) +
       "]";
  return m;
}

can_frame SdoChannel::start(const SdoRequest& r, int64_t now_ns, std::string purpose) {
  purpose_ = std::move(purpose);
  sent_ = transfer_.start(r, now_ns);
  return sent_;
}

SdoCompletion SdoChannel::complete(canopen::SdoTransfer::Event&& e, std::optional<can_frame> reply) {
  SdoCompletion c;
  c.request = transfer_.request();
  c.result = std::move(e.result);
  c.purpose = purpose_;
  c.sent = sent_;
  c.reply = reply;
  c.client_abort = e.send;
  c.error = sdo_failure_message(c.request, c.result, c.purpose, c.sent, c.reply);
  return c;
}

std::optional<SdoCompletion> SdoChannel::on_frame(const can_frame& f) {
  auto e = transfer_.on_frame(f);
  if (!e) return std::nullopt;
  return complete(std::move(*e), f);
}

std::optional<SdoCompletion> SdoChannel::check_timeout(int64_t now_ns) {
  auto e = transfer_.check_timeout(now_ns);
  if (!e) return std::nullopt;
  return complete(std::move(*e), std::nullopt);
}

std::optional<std::string> SdoClient::start(const SdoRequest& r, int64_t now_ns, std::string purpose) {
  if (!canopen::valid_node_id(r.node))
    return "SDO " + describe_sdo_request(r, purpose) + ": node-id " + std::to_string(r.node) + " is not 1..127";
  auto it = channels_.try_emplace(r.node, timeout_ns_).first;
  if (it->second.pending())
    return "node " + std::to_string(r.node) + ": " + describe_sdo_request(r, purpose) + " not started: a transfer (" +
           describe_sdo_request(it->second.request(), {}) + ") is still pending";
  const can_frame f = it->second.start(r, now_ns, std::move(purpose));
  const SendStatus s = port_.send(f);
  if (!s.ok()) {
    it->second = SdoChannel(timeout_ns_);  // nothing went out: nothing is pending
    return "node " + std::to_string(r.node) + ": " + describe_sdo_request(r, {}) + " not sent on " + port_.name() +
           ": " + s.message();
  }
  return std::nullopt;
}

bool SdoClient::pending(int node) const {
  auto it = channels_.find(node);
  return it != channels_.end() && it->second.pending();
}

void SdoClient::send_abort(const SdoCompletion& c) {
  if (c.client_abort) port_.send(*c.client_abort);  // best effort: the transfer is over anyway
}

std::optional<SdoCompletion> SdoClient::on_frame(const can_frame& f) {
  const auto id = canopen::standard_id(f);
  if (!id) return std::nullopt;
  const canopen::CobInfo info = canopen::classify_cob_id(*id);
  if (info.service != canopen::CobService::SdoResponse) return std::nullopt;
  auto it = channels_.find(info.node);
  if (it == channels_.end()) return std::nullopt;
  auto c = it->second.on_frame(f);
  if (c) send_abort(*c);
  return c;
}

std::vector<SdoCompletion> SdoClient::check_timeouts(int64_t now_ns) {
  std::vector<SdoCompletion> out;
  for (auto& [node, ch] : channels_) {
    if (auto c = ch.check_timeout(now_ns)) {
      send_abort(*c);
      out.push_back(std::move(*c));
    }
  }
  return out;
}

}  // namespace torquelab::can::master
