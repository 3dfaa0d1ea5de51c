/* link.c - see link.h. */
#include "link.h"
#include "hal.h"

void link_init(link_t *l, uint8_t chan, uint8_t uart)
{
    memset(l, 0, sizeof *l);
    l->chan = chan;
    l->uart = uart;
    m_mavlink_status[chan] = (mavlink_status_t){0};
}

bool link_recv(link_t *l, mavlink_message_t *msg)
{
    uint8_t c;
    uint8_t budget = LINK_RX_BYTES_PER_CALL;
    uint32_t now = hal_millis(); /* once a call: per byte it costs too much at 250000 baud */
    bool got = false;
    while (budget-- && hal_uart_read(l->uart, &c, 1) == 1) {
        mavlink_status_t st;
        if (!got && l->rx_st.parse_state != MAVLINK_PARSE_STATE_IDLE
            && (uint32_t)(now - l->last_rx_ms) >= LINK_GAP_MS) {
            l->rx_st.parse_state = MAVLINK_PARSE_STATE_IDLE; /* LINK_GAP_MS: a stale frame */
        }
        got = true;
        l->last_rx_ms = now;
        uint8_t r = mavlink_frame_char_buffer(&l->rx, &l->rx_st, c, msg, &st);
        if (r == MAVLINK_FRAMING_OK) {
            return true;
        }
        if (r == MAVLINK_FRAMING_BAD_CRC && mavlink_get_msg_entry(l->rx.msgid) != NULL) {
            l->bad_frames++;
        }
    }
    return false;
}

bool link_can_send(const link_t *l, uint8_t payload_len)
{
    size_t sig = m_mavlink_status[l->chan].signing != NULL ? MAVLINK_SIGNATURE_BLOCK_LEN : 0u;
    return hal_uart_tx_free(l->uart) >= (size_t)MAVLINK_NUM_NON_PAYLOAD_BYTES + payload_len + sig;
}

bool link_send(const link_t *l, const mavlink_message_t *msg)
{
    uint8_t buf[MAVLINK_NUM_NON_PAYLOAD_BYTES + MAVLINK_MAX_PAYLOAD_LEN + MAVLINK_SIGNATURE_BLOCK_LEN];
    uint16_t n = mavlink_msg_to_send_buffer(buf, msg);
    return hal_uart_write(l->uart, buf, n) == n;
}
